# Motor commands from mc_att_vel_controller to the vehicle (vaa_sim).
#
# motor_thrust is the per-motor thrust in newtons (not a normalised command).
# Motor order and spin follow PX4's quadrotor X geometry, body FRD:
#   0: front-right (+x, +y), spins counter-clockwise seen from above
#   1: rear-left   (-x, -y), spins counter-clockwise
#   2: front-left  (+x, -y), spins clockwise
#   3: rear-right  (-x, +y), spins clockwise
# When armed is false the vehicle must ignore motor_thrust and stop its motors.

std_msgs/Header header
float64[4] motor_thrust    # [N] per motor, >= 0
bool armed                 # false: motors off
