description: >-
  The paper's ground-station figure-eight x = A cos(wt), y = A sin(2wt) (A = 1 m,
  period 20 s) at 1 m altitude, in a 3 m/s gusting wind (the estimator's accuracy
  scenario).
duration: 60.0
sim:
  wind: {mean_ned: [3.0, 0.0, 0.0], gust_std: [0.5, 0.5, 0.2], gust_time_constant: 2.0}
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 5.0, do: goto, position: [1.0, 0.0, -1.0], speed: 0.5}
  - {at: 8.0, do: figure8, amplitude: 1.0, period: 20.0}
  - {at: 50.0, do: goto, position: [1.0, 0.0, -1.0], speed: 0.5}
  - {at: 53.0, do: land}
