description: >-
  On the ground, motors armed and run one at a time up to 80 % of their hover
  thrust and down (40 s): the throttle sweep of the magnetometer current
  calibration (vaa calibrate mag-current).
duration: 45.0
mission:
  - {at: 2.0, do: motor_test, duration: 40.0, peak: 0.8}
