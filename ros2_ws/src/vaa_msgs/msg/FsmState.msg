# State of the ground-station finite state machine; published on change and
# at 1 Hz with transient-local durability. No frames.

std_msgs/Header header
uint8 state             # [-] current state code, 0-99
string name             # short name of the state (e.g. "hover")
string accepted_from    # source of the command that entered this state
uint8 previous_state    # [-] state before the last transition
float64 time_in_state   # [s] time since the last transition
string message          # last refusal or notice, human readable; empty if none
