# Status of mc_att_vel_controller, for the ground station and logs.
#
# Frames: velocity_error and integrator are in body FRD (the paper's
# controller works in {B}, Sec. 4).

uint8 MODE_MANUAL=0          # RC sticks -> roll, pitch, thrust, yaw rate (RC channel 5 low)
uint8 MODE_AUTO_VELOCITY=1   # velocity setpoints (Sec. 4 controller)
uint8 MODE_AUTO_POSITION=2   # position setpoints through the outer position loop
uint8 MODE_LAND=3            # descending to touchdown, then disarm
uint8 MODE_HOLD=4            # holding position/zero velocity after a setpoint timeout
uint8 MODE_MANUAL_VELOCITY=5 # RC sticks -> velocity in the pilot frame {C}

uint8 FAILSAFE_NONE=0
uint8 FAILSAFE_SETPOINT_TIMEOUT=1   # no setpoint for the hold timeout: holding
uint8 FAILSAFE_SETPOINT_LOST=2      # no setpoint for the land timeout: landing
uint8 FAILSAFE_ESTIMATOR_INVALID=3  # estimator stale/uninitialised/fault: landing on attitude only
uint8 FAILSAFE_RC_LOST=4            # manual mode without a valid RC signal
uint8 FAILSAFE_KILLED=5             # KILL received: motors off until re-armed

# saturation bit flags
uint8 SATURATION_THRUST=1   # collective thrust clipped to its limits
uint8 SATURATION_TILT=2     # tilt clipped to the tilt limit
uint8 SATURATION_MOTOR=4    # a motor command hit its min/max thrust
uint8 SATURATION_YAW=8      # yaw torque given up by the mixer to keep thrust and roll/pitch

std_msgs/Header header
uint8 mode                              # one of MODE_*
bool armed                              # motors enabled
bool landed                             # touchdown detected
uint8 failsafe                          # one of FAILSAFE_*
geometry_msgs/Vector3 velocity_error    # [m/s] FRD, ~V = V - V_d
geometry_msgs/Vector3 integrator        # [m/s^2] FRD, delta_hat (anti-windup integrator, after eq. 20)
float64 thrust                          # [N] commanded collective thrust T_d
float64 tilt                            # [rad] commanded tilt angle from vertical
uint8 saturation                        # OR of SATURATION_* flags; 0 = nothing saturated
uint32 rejected_setpoints               # setpoints (or components) rejected since start
string message                          # last notable event, human readable
