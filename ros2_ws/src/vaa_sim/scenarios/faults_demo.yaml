description: >-
  Every fault kind once: IMU spike and NaN burst, magnetometer disturbance,
  radio loss, a weak motor, while hovering.
duration: 45.0
faults:
  - {kind: imu_spike, start: 10.0, duration: 0.0, accel: [30.0, 0.0, 0.0], gyro: [0.0, 3.0, 0.0]}
  - {kind: imu_nan, start: 12.0, duration: 0.05}
  - {kind: mag_disturbance, start: 15.0, duration: 3.0, field: [20.0e-6, 0.0, 0.0]}
  - {kind: radio_loss, start: 20.0, duration: 2.0}
  - {kind: weak_motor, start: 25.0, duration: 10.0, motor: 2, efficiency: 0.8}
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 6.0, do: hover}
  - {at: 38.0, do: land}
