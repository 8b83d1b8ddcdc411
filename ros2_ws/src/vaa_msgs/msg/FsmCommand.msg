# A request to the ground-station finite state machine to enter an integer
# state 0-99 (e.g. 1 take off, 2 hover, 3 land, 7 figure-eight, 99 stop).
# No frames.

std_msgs/Header header
uint8 state      # [-] requested state code, 0-99
string source    # who asks (e.g. "terminal", "phone", "ros2 topic pub"); empty = unknown
