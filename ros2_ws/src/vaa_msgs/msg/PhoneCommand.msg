# A command from the phone web page (phone_bridge -> ground_station_fsm).
#
# Frames: velocity is in the pilot frame {C} = NED rotated about down by the
# vehicle's yaw (x forward-level, y right-level, z down). Yaw about NED down.

uint8 MODE_NONE=0
uint8 MODE_VELOCITY=1    # fly `velocity` (phone tilt / side bar)
uint8 MODE_POSITION=2    # position control at the current position
uint8 MODE_HOVER=3       # hover button
uint8 MODE_LAND=4        # land at the current x, y, yaw

std_msgs/Header header
uint8 mode                          # one of MODE_*
geometry_msgs/Vector3 velocity      # [m/s] in {C}
float64 yaw                         # [rad] desired heading (used when yaw_lock is false and yaw_rate is 0)
float64 yaw_rate                    # [rad/s] desired yaw rate
bool yaw_lock                       # true: keep the current heading, ignore yaw and yaw_rate
string client_id                    # which phone/browser session sent it
uint32 seq                          # per-client sequence number, increasing
