# ecompass calibrator --config deploy/config/calibrator.yaml
# One calibrator serves every sensor module on the domain, with a state file per module
# ({sensor} is replaced by its sensor_id). To serve one module only: sensor-id: imu0
state: /var/lib/ecompass/calibrator-{sensor}.json
save-period: 10
# The DDS domain: without this key, ECOMPASS_DOMAIN, else 0. A value here wins over
# ECOMPASS_DOMAIN (with a warning), so leave it out where the environment chooses.
# domain: 0
log-level: info
