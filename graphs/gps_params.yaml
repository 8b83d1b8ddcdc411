# Parameters of graphs/sim.yaml for a scenario without Vicon (sim.mocap.ground_position: gps,
# e.g. `outdoor`): scripts/start.sh merges vaa_estimator's GNSS profile
# (ros2_ws/src/vaa_estimator/config/av_estimator_gps.yaml), then this file, over the nodes'
# own configuration and under the user's --params, and sets mc_quat_pos_control's gps_origin
# to the scenario's sim.mocap.gps_home. docs/LAUNCH.md, "Outdoor: GPS instead of Vicon".
mc_quat_pos_control:
  ros__parameters:
    use_mocap: false          # no Vicon: the estimator gets no mocap pose and no mocap attitude
    use_gps: true             # /uav/gps/velocity with /uav/gps/fix's position, as SOURCE_GPS
    gps_velocity_std: 0.08    # [m/s] the receiver's horizontal velocity noise (published velocity_std)
av_estimator:
  ros__parameters:
    # Merged after vaa_estimator's GNSS profile (config/av_estimator_gps.yaml: aiding_timeout,
    # still_velocity, ...; with the default aiding_timeout of 0.2 s, a 5 Hz receiver 0.1 s
    # late flapped the estimate between OK and DEGRADED, 747 changes on the ground, and the
    # controller refused ARM).
    # A sample saturated at the IMU's full scale (2000 deg/s, 16 g per axis) is a real one:
    # the default 35 rad/s refused the touchdown's (|w| 35.2 rad/s), and without the mocap
    # attitude to re-pin the tilt the estimate then stayed 14 deg off on the ground
    gyro_limit: 61.0          # [rad/s] above sqrt(3) x 34.9
    accel_limit: 272.0        # [m/s^2] above sqrt(3) x 157
    # The compass calibrated on the Vicon before going outdoors (no mocap attitude outside
    # to learn it in flight): `vaa sim --scenario velocity_steps -o vs` then
    # `vaa calibrate mag-current vs` (hard iron +-0.2 uT, coefficients +-0.02 uT/A at 95 %)
    mag_hard_iron: [2.008e-06, -1.511e-06, 2.921e-06]          # [T] FRD
    mag_current_coefficients: [2.850e-07, 1.175e-07, -2.085e-07, 1.541e-07,
                               -1.304e-07, 2.825e-07, 1.273e-07, -2.286e-07,
                               3.773e-07, 3.212e-07, 3.640e-07, 2.845e-07]   # [T/A] rows x y z
ground_station_fsm:
  ros__parameters:
    hover_height: 2.0         # [m] the GPS height wanders (about 0.5 m in 40 s): not 1 m outdoors
    fence_altitude_max: 3.0   # [m]
    landed_altitude: 2.0      # [m] DISARM on the controller's touchdown whatever the GPS height says
