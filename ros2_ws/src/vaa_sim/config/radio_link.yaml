# radio_link: the emulated 915 MHz 3DR radio between the ground station and
# the vehicle (vaa_sim/link.py documents the model). Parameters are read once
# at start (read-only). Use: --ros-args --params-file radio_link.yaml
radio_link:
  ros__parameters:
    latency: 0.010             # [s] mean one-way delay, range 0.0 to 1.0
    jitter: 0.002              # [s] half-width of the uniform delay spread, 0.0 to 0.5; per-topic order is kept
    loss_probability: 0.0      # [-] probability that a message passing the rate cap is lost, 0.0 to 1.0
    mocap_rate_cap: 40.0       # [Hz] /gs/mocap/pose -> /uav/mocap/pose cap, 0.1 to 1000 (paper: 40 Hz)
    telemetry_rate_cap: 10.0   # [Hz] /uav/estimator/state -> /gs/estimator/state cap, 0.1 to 1000
    status_rate_cap: 10.0      # [Hz] /uav/control/status -> /gs/control/status cap, 0.1 to 1000 (sent at 20 Hz)
    link_down_windows: []      # [s since node start] outages, flat [start0, end0, start1, end1, ...]; floats (12.0, not 12); start < end
    seed: 0                    # [-] seed of the loss and jitter draws, 0 to 2147483647
