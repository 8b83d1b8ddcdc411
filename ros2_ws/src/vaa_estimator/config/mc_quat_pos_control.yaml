# mc_quat_pos_control: velocity measurement for av_estimator from the 40 Hz
# mocap (differenced positions, low-passed) and optionally GPS velocity
# (vaa_estimator/mocap_velocity.py documents the filter and the outlier rules).
# Parameters are read once at start (read-only); write floats as 0.5, not 1.
# Use: --ros-args --params-file mc_quat_pos_control.yaml
mc_quat_pos_control:
  ros__parameters:
    lowpass_alpha: 0.5          # [-] weight of the new differenced velocity, 0.01 to 1.0 (1 = no filter); 0.5: -3 dB at 4.6 Hz and 25 ms delay at 40 Hz
    max_speed: 5.0              # [m/s] differenced (or GPS) speed above this is an outlier, 0.1 to 100
    max_jump: 0.5               # [m] largest distance from the constant-velocity predicted position, 0.01 to 100
    max_gap: 0.25               # [s] longer since the last accepted sample restarts differencing, 0.01 to 10
    min_dt: 0.005               # [s] closer (or equal, backwards) stamps are rejected, 0.0 to 1.0, < max_gap
    position_noise_std: 0.0005  # [m] mocap position noise per axis (sets velocity_std), 0.0 to 1.0; the simulated Vicon: 0.5 mm
    use_mocap: true             # [-] subscribe /uav/mocap/pose (false: no Vicon, outdoors), true or false
    use_gps: false              # [-] also publish /uav/gps/velocity, with /uav/gps/fix's position, as SOURCE_GPS, true or false
    gps_velocity_std: 0.05      # [m/s] GPS velocity noise per axis (published velocity_std), 0.0 to 10
    gps_delay: 0.0              # [s] GPS latency not in its stamps (0: they are measurement times, as the simulator's), 0.0 to 2.0
    gps_origin: [.nan, .nan, .nan]  # [deg, deg, m] local NED origin: latitude, longitude, WGS84 height; NaN: the first fix
