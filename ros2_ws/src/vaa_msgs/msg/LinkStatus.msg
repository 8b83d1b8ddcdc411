# Statistics of the emulated 915 MHz radio link (radio_link node). No frames.

std_msgs/Header header
bool link_up                  # false inside a link-down window
uint64 forwarded              # messages delivered since start (all topics)
uint64 dropped_loss           # messages dropped by the loss probability
uint64 dropped_rate_cap       # messages dropped by the rate cap (e.g. mocap 100 -> 40 Hz)
uint64 dropped_link_down      # messages dropped while the link was down
float64 mean_latency          # [s] mean applied latency over the last second
float64 mocap_rate            # [Hz] measured forwarded mocap rate over the last second
