# eCompass-DDS signal mapping of the reference sensor module, CAN FD variant (one 64-byte frame
# with all three sensors). Format: deploy/can/README.md.
sensor_id: 1

mounting:
  matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]

messages:
  - message: ECOMPASS_IMU_FD
    counter: {signal: IMU_COUNTER}
    crc: {signal: IMU_CRC, algorithm: crc8_sae_j1850, data_id: 0xC110}
    sensors:
      - kind: mag
        unit: uT
        axes: [MAG_X, MAG_Y, MAG_Z]
        saturated: {signal: IMU_STATUS, mask: 0x1}
      - kind: accel
        unit: g
        axes: [ACC_X, ACC_Y, ACC_Z]
        saturated: {signal: IMU_STATUS, mask: 0x2}
      - kind: gyro
        unit: deg/s
        axes: [GYR_X, GYR_Y, GYR_Z]
        saturated: {signal: IMU_STATUS, mask: 0x4}
