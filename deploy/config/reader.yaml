# ecompass reader --config deploy/config/reader.yaml  (keys = long option names; flags override)
# The sensor_id (DDS key) the module's samples are published under.
sensor-id: imu0
can: can0
# The module's CAN description: without these keys, the reference module's (its classic
# variant; `fd: true` for CAN FD), installed beside the binary. A relative path here is relative
# to this file's folder.
# dbc: my_vehicle.dbc
# mapping: my_vehicle.yaml
# The DDS domain: without this key, ECOMPASS_DOMAIN, else 0. A value here wins over
# ECOMPASS_DOMAIN (with a warning), so leave it out where the environment chooses.
# domain: 0
log-level: info
# Accelerometer and gyroscope on ecompass/raw/accel + raw/gyro (separate, the default), as one
# ecompass/raw/imu sample per CAN frame (combined: with CAN FD frames, half the samples for
# subscribers at high rates), or both (for subscribers of either).
imu-topic: separate
