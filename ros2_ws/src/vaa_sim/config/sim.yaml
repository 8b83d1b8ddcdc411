# Parameters of the live `sim` node (vaa_sim/sim_node.py).
# Vehicle, wind, sensor and fault parameters come from the scenario file
# (ros2_ws/src/vaa_sim/scenarios/<name>.yaml, see docs/SIMULATOR.md).
sim:
  ros__parameters:
    scenario: hover          # scenario name or path to a YAML file
    seed: 0                  # [-] 0 .. 2^31-1; same seed, same noise
    real_time_factor: 1.0    # [-] 0.1 .. 10 simulated seconds per wall-clock second
    actuator_timeout: 0.5    # [s] 0.05 .. 5; motors stop when /uav/actuators goes quiet
    publish_clock: false     # publish /clock (simulation time) for use_sim_time nodes
