# Parameters of phone_bridge (ground_station_fsm/phone_bridge_node.py; docs/PHONE.md).
# Read once at start (read-only). start.sh sets host, port and token_file at every start
# (--phone-host, --phone-port; a new random token). Write floats as 1.0, not 1.
# Use: phone_bridge --ros-args --params-file phone_bridge.yaml
phone_bridge:
  ros__parameters:
    # where the page and the websocket listen
    host: 127.0.0.1      # 127.0.0.1: this machine only; 0.0.0.0: the network (a phone)
    port: 0              # [-] TCP port, 0 = any free one (logged); start.sh picks 8765 up; range [0, 65535]
    token_file: ''       # pairing token file; empty: a random token, logged at start
    tls_cert: ''         # PEM certificate: https/wss (phones give motion sensors to https only)
    tls_key: ''          # its PEM private key
    state_rate: 10.0     # [Hz] vehicle state sent to the page; range [1, 20]
    # phone tilt -> velocity in the pilot frame {C} (paper Fig. 4)
    deadzone: 0.05       # [rad] tilt (and twist) below this is zero; range [0, 0.5]
    full_tilt: 0.5       # [rad] tilt that gives max_speed; range [0.1, 1.2], > deadzone
    max_speed: 1.0       # [m/s] horizontal speed limit; range [0.1, 5]
    max_climb: 0.5       # [m/s] vertical speed limit; range [0.1, 3]
    max_yaw_rate: 1.0    # [rad/s] yaw rate limit; range [0.1, 3]
    # safety
    deadman_timeout: 0.5     # [s] no valid control this long: zero velocity; range [0.1, 2]
    deadman_period: 0.1      # [s] period of the deadman's zero commands; range [0.02, 1]
    auth_timeout: 10.0       # [s] unpaired connections are closed after; range [1, 120]
    max_message_rate: 60.0   # [1/s] per client, the rest dropped and counted; range [5, 500]
    burst: 30.0              # [-] messages above the rate a client may send at once; range [1, 500]
    max_error_rate: 5.0      # [1/s] error replies per client; range [0.1, 100]
    max_command_rate: 50.0   # [Hz] highest /gs/phone/command rate; range [1, 100]
    max_clients: 8           # [-] connections at once; range [1, 64]
