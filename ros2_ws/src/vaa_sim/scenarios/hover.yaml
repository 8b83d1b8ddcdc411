description: Take off to 1 m, hover for the run, land at the end. Still air.
duration: 30.0
mission:
  - {at: 1.0, do: takeoff, altitude: 1.0}
  - {at: 5.0, do: hover}
  - {at: 25.0, do: land}
