# ecompass reader --config deploy/config/reader.yaml  (keys = long option names; flags override)
# The sensor_id (DDS key) the module's samples are published under.
sensor-id: imu0
can: can0
dbc: /usr/share/ecompass/can/ecompass_module_classic.dbc
mapping: /usr/share/ecompass/can/ecompass_module_classic.yaml
# The DDS domain: without this key, ECOMPASS_DOMAIN, else 0. A value here wins over
# ECOMPASS_DOMAIN (with a warning), so leave it out where the environment chooses.
# domain: 0
log-level: info
# Accelerometer and gyroscope on ecompass/raw/accel + raw/gyro (separate, the default), as one
# ecompass/raw/imu sample per CAN frame (combined: with CAN FD frames, half the samples for
# subscribers at high rates), or both (for subscribers of either).
imu-topic: separate
