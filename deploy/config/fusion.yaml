# ecompass fusion --config deploy/config/fusion.yaml
# A standby instance on another machine uses the same file with a lower strength.
sensor-id: imu0
filter: ekf
strength: 100
# declination-deg: 3.2          # or, from the World Magnetic Model:
# position: [52.52, 13.40, 34]  # latitude, longitude (deg), height above WGS-84 (m)
stale-after: 0.5
domain: 0
log-level: info
