description: >-
  Foreign vehicle (see foreign_hover), figure-eight (2 m, 14 s) in a 3 m/s gusty wind,
  started in the air; the motion capture is lost for good after 15 s.
duration: 60.0
sim:
  initial_position_ned: [0.0, 0.0, -1.5]
  initial_velocity_ned: [0.0, 1.795, 0.0]
  vehicle:   # "light": not the estimator's vehicle (Iris, 1.5 kg, c 0.05, thrust drag model)
    mass: 1.05                       # -30 %
    inertia: [0.0204, 0.0204, 0.0387]
    drag_coefficient: 0.1            # x2
    drag_model: rotor_speed          # another rotor model
    motor_time_constant: 0.02        # the Iris' (the stand-in autopilot cannot fly 35 ms at 35 deg)
    max_thrust: 7.0
    rotor_radius: 0.1
  imu: {accel_turn_on_bias_std: 0.1, gyro_turn_on_bias_std: 0.01}
  mag: {rate: 100.0}
  # 3 m/s mean wind; Dryden (MIL-F-8785C) light low-altitude turbulence for it at 1.5 m:
  # sigma_w = 0.1 W20 = 0.3 m/s, sigma_u = sigma_w / (0.177 + 0.000823 h_ft)^0.4 = 0.6 m/s,
  # L_u = h_ft / (0.177 + 0.000823 h_ft)^1.2 = 12 m, tau = L_u / W = 4 s
  wind: {mean_ned: [2.4, 1.8, 0.0], gust_std: [0.6, 0.6, 0.3], gust_time_constant: 4.0}
faults:
  - {kind: mocap_dropout, start: 15.0, duration: 45.0}
mission:
  - {at: 0.0, do: figure8, amplitude: 2.0, period: 14.0}
