# Radio-control transmitter input. No frames.
# Channel mapping (0-based index into channels):
#   0 roll  (+1 = right), 1 pitch (+1 = nose down / forward),
#   2 throttle (-1 = idle, +1 = full), 3 yaw (+1 = clockwise seen from above),
#   4 mode switch (< 0 manual, >= 0 autonomous; the paper's channel 5),
#   5-7 auxiliary.

std_msgs/Header header
float32[8] channels   # [-] normalised stick/switch positions in [-1, 1]
bool valid            # false: signal lost (failsafe)
