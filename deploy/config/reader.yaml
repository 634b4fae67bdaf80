# ecompass reader --config deploy/config/reader.yaml  (keys = long option names; flags override)
sensor-id: imu0
can: can0
dbc: /usr/share/ecompass/can/ecompass_module_classic.dbc
mapping: /usr/share/ecompass/can/ecompass_module_classic.yaml
domain: 0
log-level: info
