description: >-
  1 m/s velocity steps in x, y and z (heading frame, as the phone commands them)
  and a 90 deg yaw change, in a 3 m/s mean wind.
duration: 40.0
sim:
  wind: {mean_ned: [3.0, 0.0, 0.0], gust_std: [0.2, 0.2, 0.1], gust_time_constant: 2.0}
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 6.0, do: hover}
  - {at: 8.0, do: velocity, velocity: [1.0, 0.0, 0.0], frame: heading}
  - {at: 11.0, do: velocity, velocity: [0.0, 0.0, 0.0], frame: heading}
  - {at: 14.0, do: velocity, velocity: [0.0, 1.0, 0.0], frame: heading}
  - {at: 17.0, do: velocity, velocity: [0.0, 0.0, 0.0], frame: heading}
  - {at: 20.0, do: velocity, velocity: [0.0, 0.0, -0.5], frame: heading}
  - {at: 22.0, do: velocity, velocity: [0.0, 0.0, 0.5], frame: heading}
  - {at: 24.0, do: hover}
  - {at: 26.0, do: yaw, yaw_deg: 90.0}
  - {at: 32.0, do: land}
