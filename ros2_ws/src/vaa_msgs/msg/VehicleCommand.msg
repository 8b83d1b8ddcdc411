# Discrete commands to the vehicle (ground station -> radio_link -> controller).
# No frames.

uint8 ARM=1      # arm (accepted only when the estimator is healthy and thrust is low)
uint8 DISARM=2   # disarm (accepted only when landed)
uint8 KILL=3     # motors off at once, whatever the state

std_msgs/Header header
uint8 command    # one of ARM, DISARM, KILL
string source    # who sent it, for logs (e.g. "ground_station_fsm")
