description: Hover then a slow figure-eight in a 3 m/s mean wind with 1 m/s gusts.
duration: 60.0
sim:
  wind: {mean_ned: [2.5, 1.5, 0.0], gust_std: [1.0, 1.0, 0.3], gust_time_constant: 3.0}
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 6.0, do: hover}
  - {at: 15.0, do: goto, position: [1.0, 0.0, -1.0], speed: 0.5}
  - {at: 18.0, do: figure8, amplitude: 1.0, period: 20.0}
  - {at: 50.0, do: goto, position: [1.0, 0.0, -1.0], speed: 0.5}
  - {at: 54.0, do: land}
