# eCompass-DDS signal mapping of the reference sensor module, classic CAN variant.
# Read by ecompass::transport::load_mapping() (transport/include/ecompass/transport/mapping.hpp);
# the format is described in deploy/can/README.md.
sensor_id: 1

# Sensor -> body (FRD) rotation applied to every sensor unless a sensor gives its own.
# Either `matrix` (row-major 3x3, body = M * sensor) or `rpy_deg: [roll, pitch, yaw]`
# (M = Rz(yaw) * Ry(pitch) * Rx(roll)). The reference module is mounted aligned with the body.
mounting:
  matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]

messages:
  - message: ECOMPASS_MAG
    counter: {signal: MAG_COUNTER}
    crc: {signal: MAG_CRC, algorithm: crc8_sae_j1850, data_id: 0x0110}
    sensors:
      - kind: mag
        unit: uT
        axes: [MAG_X, MAG_Y, MAG_Z]
        saturated: {signal: MAG_STATUS, equals: 1}  # 1 "Saturated" (VAL_ table)

  - message: ECOMPASS_ACCEL
    counter: {signal: ACC_COUNTER}
    crc: {signal: ACC_CRC, algorithm: crc8_sae_j1850, data_id: 0x0111}
    sensors:
      - kind: accel
        unit: g
        axes: [ACC_X, ACC_Y, ACC_Z]
        saturated: {signal: ACC_STATUS, equals: 1}  # 1 "Saturated" (VAL_ table)

  - message: ECOMPASS_GYRO
    counter: {signal: GYR_COUNTER}
    crc: {signal: GYR_CRC, algorithm: crc8_sae_j1850, data_id: 0x0112}
    sensors:
      - kind: gyro
        unit: deg/s
        axes: [GYR_X, GYR_Y, GYR_Z]
        saturated: {signal: GYR_STATUS, equals: 1}  # 1 "Saturated" (VAL_ table)
