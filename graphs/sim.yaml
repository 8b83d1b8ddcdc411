# The simulation graph: the simulated vehicle, the flight stack and the ground station.
#   python scripts/launch.py graphs/sim.yaml                 # until Ctrl-C
#   python scripts/launch.py graphs/sim.yaml --duration 30   # stops itself, exit 0 if clean
#   python scripts/launch.py graphs/sim.yaml --dry-run       # the command lines
# Format: docs/LAUNCH.md. Groups (--only): `uav` is what runs on the vehicle; the
# simulator stands in for the vehicle's hardware (IMU, magnetometer, motors), so it
# belongs there. `gs` is the ground station; radio_link (the emulated radio that joins
# both sides) sits there, next to the Vicon it relays.
# Every node uses absolute topic names (/uav/..., /gs/...): namespaces name the nodes
# (/uav/av_estimator). `--namespace uav2` starts a second, separate graph: it prefixes
# the node namespaces and remaps every topic listed under `topics:` to /uav2/...
# `process: vehicle`: the four vehicle nodes run in one process (one rclpy context, one
# executor; docs/LAUNCH.md, "Process groups"); --no-process-groups gives each its own.
description: simulated vehicle, estimator, controller and ground station

# Every topic the nodes publish or subscribe (tests/test_start.py checks the recorded
# flight against this list). /rosout, /parameter_events and /clock stay shared.
topics:
  - /gs/command
  - /gs/control/status
  - /gs/estimator/state
  - /gs/fsm/command
  - /gs/fsm/state
  - /gs/link/status
  - /gs/mocap/pose
  - /gs/phone/command
  - /gs/setpoint
  - /gs/setpoint/external
  - /sim/rc/set
  - /sim/status
  - /sim/truth
  - /sim/truth/low_rate
  - /sim/truth/odom
  - /uav/actuators
  - /uav/command
  - /uav/control/attitude_setpoint
  - /uav/control/status
  - /uav/esc
  - /uav/estimator/odom
  - /uav/estimator/state
  - /uav/estimator/telemetry
  - /uav/gps/fix
  - /uav/gps/velocity
  - /uav/imu
  - /uav/mag
  - /uav/mocap/pose
  - /uav/rc
  - /uav/setpoint
  - /uav/velocity/measured

# --record DIR: the recorder runs at a lower priority than the flight stack (it buffers).
recorder:
  nice: 5

defaults:
  restart: never          # in simulation a crash is a bug to see, not to hide
  # Every node runs on the simulator's /clock (lockstep simulated time; docs/SIMULATOR.md).
  # scripts/start.sh --realtime turns this off for a free-running, wall-clock flight.
  parameters: {use_sim_time: true}

nodes:
  - name: sim
    package: vaa_sim
    executable: sim
    namespace: /uav
    group: uav
    process: vehicle
    param_files: [$(find-pkg-share vaa_sim)/config/sim.yaml]
    parameters: {use_sim_time: false}   # the simulator is the clock

  - name: radio_link
    package: vaa_sim
    executable: radio_link
    namespace: /gs
    group: gs
    param_files: [$(find-pkg-share vaa_sim)/config/radio_link.yaml]

  - name: mc_quat_pos_control
    package: vaa_estimator
    executable: mc_quat_pos_control
    namespace: /uav
    group: uav
    process: vehicle
    param_files: [$(find-pkg-share vaa_estimator)/config/mc_quat_pos_control.yaml]

  - name: av_estimator
    package: vaa_estimator
    executable: av_estimator
    namespace: /uav
    group: uav
    process: vehicle
    param_files: [$(find-pkg-share vaa_estimator)/config/av_estimator.yaml]

  - name: mc_att_vel_controller
    package: vaa_controller
    executable: mc_att_vel_controller
    namespace: /uav
    group: uav
    process: vehicle
    param_files: [$(find-pkg-share vaa_controller)/config/mc_att_vel_controller.yaml]

  # The ground-station state machine owns the terminal (one integer per line).
  # Stopping the graph stops it first, so it can land the vehicle.
  - name: ground_station_fsm
    package: ground_station_fsm
    executable: ground_station_fsm
    namespace: /gs
    group: gs
    console: true
    stop_timeout: 30.0    # time to land before the rest of the graph is stopped
    param_files: [$(find-pkg-share ground_station_fsm)/config/ground_station_fsm.yaml]
    # take-off waits until the simulator reports 2 s of complete control periods
    parameters: {use_sim_time: true, require_sim_at_speed: true}
    # the ground station hears the vehicle through the radio (10 Hz telemetry)
    remap: {/uav/estimator/state: /gs/estimator/state, /uav/control/status: /gs/control/status}

  # One throttled line of FSM state, position, speed and attitude error.
  - name: status_line
    package: ground_station_fsm
    executable: status_line
    namespace: /gs
    group: gs
    nice: 10              # a display: it yields the CPU to the flight stack

  # The live view in the Foxglove app (docs/BAGS.md, "Foxglove"): optional, started
  # by `launch.py --with foxglove_bridge` (start.sh --foxglove). It subscribes a topic
  # only while a Foxglove client shows it.
  - name: foxglove_bridge
    package: vaa_tools
    executable: foxglove_bridge
    namespace: /gs
    group: gs
    optional: true
    nice: 10              # a display: it yields the CPU to the flight stack

  # The phone web page and its websocket (docs/PHONE.md): tilt the phone to fly in
  # state 17. start.sh gives it a port, the host and a pairing token file per start.
  - name: phone_bridge
    package: ground_station_fsm
    executable: phone_bridge
    namespace: /gs
    group: gs
    param_files: [$(find-pkg-share ground_station_fsm)/config/phone_bridge.yaml]
