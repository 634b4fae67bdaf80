modules:
  - sensor_id: 1
    name: front
    messages:
      - message: ECOMPASS_MAG
        counter: {signal: MAG_COUNTER, resync_after_rejects: 3, resync_gap_s: 0.5}
        crc: {signal: MAG_CRC, algorithm: crc8_sae_j1850, data_id: 0x0110}
        sensors:
          - {kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z], mounting: {rpy_deg: [0, 0, 90]}}
  - sensor_id: 2
    mounting: {matrix: [[1, 0, 0], [0, -1, 0], [0, 0, -1]]}
    messages:
      - message: ECOMPASS_ACCEL
        sensors:
          - {kind: accel, unit: g, axes: [ACC_X, ACC_Y, ACC_Z]}
