# ecompass calibrator --config deploy/config/calibrator.yaml
sensor-id: imu0
state: /var/lib/ecompass/calibrator-imu0.json
save-period: 10
domain: 0
log-level: info
