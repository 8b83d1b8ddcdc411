# Parameters of the live `sim` node (vaa_sim/sim_node.py).
# Vehicle, wind, sensor and fault parameters come from the scenario file
# (ros2_ws/src/vaa_sim/scenarios/<name>.yaml, see docs/SIMULATOR.md).
sim:
  ros__parameters:
    scenario: hover          # scenario name or path to a YAML file
    seed: 0                  # [-] 0 .. 2^31-1; same seed, same noise
    lockstep: true           # wait for the flight stack's command after every IMU sample; false: free-running
    lockstep_timeout: 0.5    # [s] 0.01 .. 10 of wall time; a period without its command by then is missed (counted, logged)
    real_time_factor: 1.0    # [-] 0.1 .. 10 simulated seconds per wall-clock second (lockstep: at most)
    actuator_timeout: 0.5    # [s] 0.05 .. 5 of simulated time; motors stop when /uav/actuators goes quiet
    publish_clock: true      # publish /clock (simulation time) for the use_sim_time nodes
    clock_rate: 50.0         # [Hz] 10 .. 1000 /clock messages per simulated second
    stats_file: ''           # write the flight's timing and referee figures as JSON here at exit ('' = none)
    fail_on_unsafe: true     # exit 1 when the referee judged the flight unsafe (tilt > 60 deg, crash)
