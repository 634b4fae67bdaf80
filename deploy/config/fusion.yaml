# ecompass fusion --config deploy/config/fusion.yaml
# One fusion serves every sensor module on the domain. To serve one module only: sensor-id: imu0
# A standby instance on another machine uses the same file with a lower strength.
filter: ekf
strength: 100
# declination-deg: 3.2          # or, from the World Magnetic Model:
# position: [52.52, 13.40, 34]  # latitude, longitude (deg), height above WGS-84 (m)
stale-after: 0.5
# The DDS domain: without this key, ECOMPASS_DOMAIN, else 0. A value here wins over
# ECOMPASS_DOMAIN (with a warning), so leave it out where the environment chooses.
# domain: 0
log-level: info
