description: >-
  Outdoors, no Vicon: a u-blox M8/M9 class GPS is the only velocity and position aid
  (5 Hz, 0.1 s latency, velocity noise 0.08 m/s horizontal and 0.15 m/s vertical, a
  position error wandering 0.5 m horizontally and 1 m vertically per axis with a 300 s
  correlation time), rotor vibration on the IMU and a 3 m/s gusting wind. Live
  (scripts/start.sh --scenario outdoor) the ground station takes the GPS position and the
  estimator the GPS velocity (graphs/gps_params.yaml; docs/LAUNCH.md, "Outdoor").
duration: 60.0
sim:
  wind: {mean_ned: [3.0, 0.0, 0.0], gust_std: [0.5, 0.5, 0.2], gust_time_constant: 2.0}
  imu:
    vibration_accel_amplitude: [1.0, 1.0, 2.0]   # [m/s^2] per rotor at hover, FRD
    vibration_accel_noise_std: 1.0               # [m/s^2] broadband at hover
    vibration_gyro_noise_std: 0.01               # [rad/s] broadband at hover
  mocap:
    gps_enabled: true
    gps_rate: 5.0
    gps_latency: 0.1
    gps_velocity_noise_std: 0.08
    gps_vertical_velocity_noise_std: 0.15
    gps_position_error_std: 0.5
    gps_vertical_position_error_std: 1.0
    gps_position_error_time_constant: 300.0
    gps_home: [-35.2777, 149.1185, 580.0]        # Canberra, where the magnetometer's field is from
    ground_position: gps
mission:
  - {at: 1.0, do: takeoff, altitude: 2.0}
  - {at: 8.0, do: figure8, amplitude: 1.0, period: 20.0}
  - {at: 50.0, do: hover}
  - {at: 53.0, do: land}
