# A setpoint for mc_att_vel_controller (or for the FSM in state 20, on
# /gs/setpoint/external). ros2 topic pub fills omitted fields with zero, so
# the mode is explicit: mode 0 (not set) is refused with a message, and a
# velocity command never reads as "fly to the origin". NaN or Inf in a field
# that the mode uses is refused.
#
# Frames (field `frame`):
#   FRAME_WORLD   {A}: NED world frame (x north, y east, z down).
#   FRAME_HEADING {C}: {A} rotated about down (z) by the vehicle's current yaw
#                      (the pilot frame of Sec. 4: x forward-level, y right-level, z down).
#   FRAME_BODY    {B}: FRD body frame.
# `velocity` and `acceleration` are expressed in `frame`. `position` is an
# absolute NED position in FRAME_WORLD; in FRAME_HEADING and FRAME_BODY it is
# an offset from the vehicle's current position expressed in that frame.
# Altitude is negative z: z = -1.0 is 1 m above the origin.

uint8 MODE_NOT_SET=0
uint8 MODE_POSITION=1            # track `position`
uint8 MODE_VELOCITY=2            # track `velocity`
uint8 MODE_POSITION_VELOCITY=3   # track `position` with `velocity` as feed-forward

uint8 YAW_HOLD=0                 # keep the current heading
uint8 YAW_ANGLE=1                # track `yaw`
uint8 YAW_RATE=2                 # track `yaw_rate`

uint8 FRAME_WORLD=0
uint8 FRAME_HEADING=1
uint8 FRAME_BODY=2

std_msgs/Header header
uint8 mode                          # one of MODE_*; 0 is refused
uint8 frame                         # one of FRAME_*
geometry_msgs/Vector3 position      # [m] see the frame note above
geometry_msgs/Vector3 velocity      # [m/s] in `frame`
geometry_msgs/Vector3 acceleration  # [m/s^2] in `frame`, feed-forward; zero if unused
uint8 yaw_mode                      # one of YAW_*
float64 yaw                         # [rad] heading about NED down, 0 = north, positive clockwise seen from above
float64 yaw_rate                    # [rad/s] about NED down
