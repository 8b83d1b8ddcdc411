# Electronic speed controller telemetry, used by av_estimator to remove the
# motor-current interference from the magnetometer. Motor order as in
# ActuatorCommand. No frames.

std_msgs/Header header
float64[4] current    # [A] per motor
float64[4] rpm        # [rev/min] per motor
float64 voltage       # [V] battery voltage
