# ecompass reader --config deploy/config/reader.yaml  (keys = long option names; flags override)
sensor-id: imu0
can: can0
dbc: /usr/share/ecompass/can/ecompass_module_classic.dbc
mapping: /usr/share/ecompass/can/ecompass_module_classic.yaml
domain: 0
log-level: info
# Accelerometer and gyroscope on ecompass/raw/accel + raw/gyro (separate, the default), as one
# ecompass/raw/imu sample per CAN frame (combined: with CAN FD frames, half the samples for
# subscribers at high rates), or both (for subscribers of either).
imu-topic: separate
