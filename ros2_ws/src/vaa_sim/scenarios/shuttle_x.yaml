description: >-
  Back and forth along x at 0.3 m/s over 2 m (the authors' drag-identification
  shuttle), still air, for regressing a_x / a_z on V_x (paper Fig. 6).
duration: 60.0
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 6.0, do: hover}
  - {at: 8.0, do: shuttle, axis: x, speed: 0.3, distance: 2.0}
  - {at: 52.0, do: goto, position: [0.0, 0.0, -1.0], speed: 0.3}
  - {at: 55.0, do: land}
