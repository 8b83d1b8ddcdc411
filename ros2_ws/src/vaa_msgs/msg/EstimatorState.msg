# Output of av_estimator: the two coupled nonlinear complementary filters of
# Bangura et al. 2015, Sec. 3 (Filter 1 in the body frame, eqs. 6-8;
# Filter 2 in the inertial frame, eqs. 9-11). One message per IMU sample.
#
# Frames: world {A} = NED (x north, y east, z down; gravity +g along z).
#         body  {B} = FRD (x forward, y right, z down; thrust along -z).
# Every quaternion rotates body FRD -> world NED (q_ned_frd), i.e. v_ned = q * V_frd.
# header.stamp: time of the IMU sample this estimate belongs to; header.frame_id: "ned".

# status values
uint8 STATUS_UNINITIALIZED=0   # no IMU data yet
uint8 STATUS_ALIGNING=1        # averaging accelerometer + magnetometer while still (Remark 3)
uint8 STATUS_OK=2              # running with inertial velocity aiding (filters coupled)
uint8 STATUS_DEGRADED=3        # running on Filter 1 alone: aiding stale, coupling off (Sec. 6.3)
uint8 STATUS_FAULT=4           # inputs rejected for too long; the estimate must not be used

std_msgs/Header header
uint8 status                   # one of STATUS_*
bool initialized               # true once attitude has been initialised; false -> do not fly on it
bool inertial_aiding           # true while a fresh Vicon/GPS velocity is in use and coupling is on

geometry_msgs/Quaternion attitude                  # [-] FRD->NED, the estimate the controller uses
geometry_msgs/Quaternion attitude_body_filter      # [-] FRD->NED, R1 of Filter 1 (eq. 6c)
geometry_msgs/Quaternion attitude_inertial_filter  # [-] FRD->NED, R2 of Filter 2 (eq. 9b)

geometry_msgs/Vector3 velocity_body       # [m/s] FRD, V1: air-relative body velocity (eq. 6a)
geometry_msgs/Vector3 velocity_world      # [m/s] NED, v2: ground velocity (eq. 9a)
geometry_msgs/Vector3 position_world      # [m] NED, the last mocap/GPS position moved on by v2 (not filtered; 0 before any)
geometry_msgs/Vector3 wind_world          # [m/s] NED, W: wind velocity (eq. 9d), W = v2 - R1 V1 at rest
geometry_msgs/Vector3 angular_velocity    # [rad/s] FRD, gyro minus the gyro_bias estimate

geometry_msgs/Vector3 gyro_bias                   # [rad/s] FRD, b1w of Filter 1 (eq. 6f)
geometry_msgs/Vector3 accel_bias                  # [m/s^2] FRD, b1a of Filter 1 (eq. 6e)
geometry_msgs/Vector3 gyro_bias_inertial_filter   # [rad/s] FRD, b2w of Filter 2
geometry_msgs/Vector3 accel_bias_inertial_filter  # [m/s^2] FRD, b2a of Filter 2

float64 scale_body_filter       # [-] u1 of X1 = u1 R1 (eq. 6b); 1 at start
float64 scale_inertial_filter   # [-] u2 of X2 = u2 R2 (eq. 9c); 1 at start

float64 drag_coefficient        # [s/m] c of K_r = diag(c, c, 0) in D = -T K_r V (eq. 4)
bool drag_adapting              # true while c is being estimated online (aiding valid, thrust high)

# health and innovations
float64 velocity_innovation_body    # [m/s] norm of ~V1 = V1_hat - V1_meas (drag + vertical aiding)
float64 velocity_innovation_world   # [m/s] norm of ~v2 = v2_hat - v2_meas; NaN when no aiding
float64 mag_innovation              # [rad] yaw-only magnetometer residual angle (eq. 7c)
float64 filter_disagreement         # [rad] angle of R1 R2^T: how far the two filters disagree
float64 aiding_age                  # [s] age of the last accepted velocity measurement; +Inf if none
uint32 rejected_imu_samples         # NaN/Inf/out-of-range IMU samples dropped since start
uint32 rejected_velocity_measurements  # velocity measurements gated out since start
uint32 aiding_resets                # times aiding was lost and regained since start

# what is observable now (docs/ESTIMATOR.md, "Observability")
bool accel_bias_observable          # the accelerometer bias is being estimated (aided, and the mocap attitude pins the tilt or the vehicle accelerates); held otherwise
float64 drag_coefficient_std        # [s/m] standard deviation of the online drag_coefficient; NaN before its first fit
bool drag_known                     # the c Filter 1 uses (the online one once it is more certain than the configured one) has a relative std below drag_confidence
bool wind_observable                # aided, in the air, and c trusted: wind_world means something (in a steady hover only c W is observable)
