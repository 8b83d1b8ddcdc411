# Ground truth from vaa_sim, for evaluation only (never used by the flight code).
#
# Frames: world {A} = NED, body {B} = FRD; attitude rotates FRD -> NED.

std_msgs/Header header
geometry_msgs/Vector3 position            # [m] NED position of the centre of mass
geometry_msgs/Vector3 velocity            # [m/s] NED ground velocity v
geometry_msgs/Vector3 acceleration        # [m/s^2] NED acceleration dv/dt
geometry_msgs/Quaternion attitude         # [-] FRD->NED
geometry_msgs/Vector3 angular_velocity    # [rad/s] FRD body rates
geometry_msgs/Vector3 wind                # [m/s] NED wind velocity at the vehicle
geometry_msgs/Vector3 velocity_air_body   # [m/s] FRD air-relative velocity V = R^T (v - wind)
geometry_msgs/Vector3 specific_force      # [m/s^2] FRD true specific force (noise- and bias-free accelerometer)
geometry_msgs/Vector3 gyro_bias           # [rad/s] FRD true gyroscope bias
geometry_msgs/Vector3 accel_bias          # [m/s^2] FRD true accelerometer bias
float64[4] rotor_speed                    # [rad/s] per motor (ActuatorCommand order)
float64[4] motor_thrust                   # [N] per motor, after motor dynamics
float64 thrust                            # [N] collective thrust T
float64 drag_coefficient                  # [s/m] true rotor-drag coefficient c
bool landed                               # on the ground (touching down or resting)
bool armed                                # motors enabled (ActuatorCommand.armed as received)
