# Velocity aiding measurement for av_estimator, from mc_quat_pos_control
# (Vicon/motion capture or GPS) or from the rotor-drag model (eq. 4).
#
# Frames: world {A} = NED, body {B} = FRD; attitude rotates FRD -> NED.
# header.stamp: the time the measurement is valid at (mocap/GPS sample time,
# not the time it arrived); header.frame_id: "ned".

uint8 SOURCE_UNKNOWN=0
uint8 SOURCE_MOCAP=1     # differenced motion-capture positions
uint8 SOURCE_GPS=2       # GNSS receiver velocity
uint8 SOURCE_DRAG=3      # rotor-drag model inversion, V = a_xy / (c a_z) (eq. 4)

std_msgs/Header header
uint8 source                               # one of SOURCE_*

geometry_msgs/Vector3 velocity_world       # [m/s] NED ground velocity v
bool world_valid                           # velocity_world may be used
geometry_msgs/Vector3 velocity_body        # [m/s] FRD body velocity V
bool body_valid                            # velocity_body may be used

geometry_msgs/Vector3 position_world       # [m] NED position of the body origin (mocap/GPS)
bool position_valid                        # position_world may be used
geometry_msgs/Quaternion attitude          # [-] FRD->NED attitude from mocap (for the yaw alignment, eq. 21)
bool attitude_valid                        # attitude may be used

float64 velocity_std                       # [m/s] 1-sigma noise per axis of velocity_world; 0 if unknown
float64 velocity_delay                     # [s] velocity_world describes the motion this long before header.stamp (differencing + low-pass); 0 if none
uint32 rejected_samples                    # samples dropped as outliers since start
