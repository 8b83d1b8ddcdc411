# Parameters of ground_station_fsm (ground_station_fsm/ground_station_fsm_node.py).
# Read once at start (read-only). Ranges and meaning: ground_station_fsm.machine.PARAMETERS
# and docs/GROUND_STATION.md. Write floats as 1.0, not 1.
# Use: ground_station_fsm --ros-args --params-file ground_station_fsm.yaml
ground_station_fsm:
  ros__parameters:
    # trajectories
    hover_height: 1.0  # [m] take-off/hover altitude; range [0.2, 10]
    climb_speed: 0.5  # [m/s] take-off climb; range [0.05, 3]
    land_speed: 0.4  # [m/s] landing descent; range [0.05, 3]
    cruise_speed: 0.5  # [m/s] lines, waypoints; range [0.05, 3]
    accel: 1.0  # [m/s^2] ramps of lines and steps; range [0.1, 10]
    brake_accel: 1.0  # [m/s^2] deceleration when a state starts; range [0.1, 10]
    dwell: 1.0  # [s] wait at each waypoint; range [0, 60]
    corner_dwell: 0.5  # [s] wait at rectangle corners, shuttle ends; range [0, 60]
    compass_radius: 1.0  # [m] N/E/S/W waypoints from the origin (state 4); range [0.1, 10]
    figure8_x: 1.2  # [m] figure-eight half length; range [0.1, 10]
    figure8_y: 0.6  # [m] figure-eight half width; range [0.05, 10]
    figure8_period: 10.0  # [s] one figure-eight; range [2, 120]
    curve_cycles: 1  # [-] figure-eight and circle repetitions; range [1, 100]
    curve_ramp: 2.0  # [s] phase ramp at both ends of the curves; range [0.1, 30]
    circle_radius: 0.8  # [m] circle radius; range [0.1, 10]
    circle_period: 8.0  # [s] one circle; range [2, 120]
    rectangle_x: 2.0  # [m] rectangle side along x; range [0.1, 10]
    rectangle_y: 1.2  # [m] rectangle side along y; range [0.1, 10]
    rectangle_speed: 0.6  # [m/s] rectangle sides; range [0.05, 3]
    shuttle_length: 2.6  # [m] shuttle end to end; range [0.2, 20]
    shuttle_speed: 0.8  # [m/s] constant-speed shuttle legs; range [0.05, 3]
    shuttle_cycles: 2  # [-] shuttles across and back; range [1, 100]
    step_speed: 0.5  # [m/s] velocity-step amplitude; range [0.05, 3]
    step_time: 2.0  # [s] each velocity step held; range [0.1, 30]
    waypoint_yaw_rate: 0.5  # [rad/s] turns at waypoints; range [0.05, 5]
    fit_margin: 0.1  # [m] patterns kept this far inside the fence; range [0, 1]
    # geofence
    fence_x: 1.7  # [m] geofence: -this <= x (north) <= this; range [0.1, 100]
    fence_y: 1.7  # [m] geofence: -this <= y (east) <= this; range [0.1, 100]
    fence_altitude_min: 0.0  # [m] geofence lowest altitude (the floor); range [0, 100]
    fence_altitude_max: 1.5  # [m] geofence highest altitude; range [0.1, 100]
    fence_v_xy: 3.0  # [m/s] horizontal speed limit; range [0.05, 20]
    fence_v_z: 1.5  # [m/s] vertical speed limit; range [0.05, 10]
    fence_edge_decel: 0.5  # [m/s^2] velocity mode: speed towards a face <= sqrt(2 x this x distance); range [0.05, 10]
    fence_accel: 5.0  # [m/s^2] acceleration feed-forward limit; range [0.1, 50]
    # state machine
    arm_retry_period: 0.5  # [s] ARM repeated; range [0.05, 10]
    arm_timeout: 5.0  # [s] take-off abandoned if not armed; range [0.1, 60]
    disarm_retry_period: 0.5  # [s] DISARM repeated; range [0.05, 10]
    touchdown_time: 1.0  # [s] landed this long before DISARM; range [0.05, 10]
    landed_altitude: 0.2  # [m] DISARM only below this altitude; range [0.01, 2]
    takeoff_tolerance: 0.15  # [m] hover height reached; range [0.01, 1]
    takeoff_timeout: 10.0  # [s] after the climb: hover anyway; range [0.1, 120]
    external_timeout: 0.5  # [s] external setpoints older than this: hold; range [0.05, 10]
    phone_timeout: 0.5  # [s] phone commands older than this: hold; range [0.05, 10]
    pose_timeout: 0.5  # [s] mocap pose freshness; range [0.05, 10]
    estimator_timeout: 0.5  # [s] estimator state freshness; range [0.05, 10]
    kill_repeat_time: 1.0  # [s] KILL repeated; range [0.05, 10]
    yaw_rate_max: 1.0  # [rad/s] yaw slew/rate limit; range [0.05, 10]
    velocity_slew: 2.0  # [m/s^2] phone velocity change limit; range [0.1, 20]
    # node
    waypoint_file: ''  # YAML waypoints of state 5 (re-read at each request of 5); '' = none
    setpoint_rate: 50.0  # [Hz] /gs/setpoint and FSM step rate; range [5, 200]
    state_rate: 1.0  # [Hz] /gs/fsm/state repeat rate (also on every change); range [0.1, 50]
    phone_disconnect_timeout: 2.0  # [s] no PhoneCommand at all = phone gone; range [0.1, 60]
    terminal: true  # read commands from stdin
