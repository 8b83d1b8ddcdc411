#!/usr/bin/env bash
# Fly the simulated quadrotor: builds what is missing, starts the whole node graph
# (graphs/sim.yaml) and gives this terminal to the ground-station prompt.
#
#   scripts/start.sh                                   # interactive: type 1, 2, 7, 3 ...
#   scripts/start.sh --scenario figure8                # the same in the figure8 wind
#   scripts/start.sh --headless --scenario figure8 --duration 60 --record out/flight1
#
# Run with --help for every option. Exit code: 0 after a clean stop (the FSM quit
# after landing, or --duration elapsed and everything stopped cleanly), 1 if a node
# failed, 2 on bad usage, 130 after Ctrl-C.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  cat <<'EOF'
usage: scripts/start.sh [--headless] [--scenario NAME] [--duration S] [--record DIR]
                        [--script FILE] [--params FILE] [--realtime] [--no-status]
                        [--phone-host HOST] [--phone-port PORT] [--phone-cert FILE
                        --phone-key FILE] [--no-phone] [--foxglove] [--foxglove-port PORT]
                        [--list-scenarios]

Starts the simulated vehicle and the flight stack (sim, radio_link,
mc_quat_pos_control, av_estimator, mc_att_vel_controller, ground_station_fsm,
status_line, phone_bridge) with scripts/launch.py, after `scripts/setup.sh` if
anything needs building.

  --scenario NAME   simulator scenario (wind, vehicle, faults; `--list-scenarios`);
                    default hover. Its `mission` is for batch runs (`vaa sim`):
                    live, the ground-station FSM flies. A scenario without Vicon
                    (`outdoor`: GPS only) also gets graphs/gps_params.yaml
  --headless        no prompt: the FSM reads --script FILE, by default
                    flights/NAME.txt (flights/hover.txt if there is none), and the
                    graph ends when the FSM quits after landing
  --duration S      stop the whole graph after S seconds (airborne: the FSM lands first)
  --record DIR      record every topic into the rosbag2 MCAP bag DIR (must not exist)
  --script FILE     feed the FSM from FILE (one command per line, `sleep S` waits)
  --params FILE     parameter overrides (`node_name: {ros__parameters: {...}}`)
  --realtime        free-running simulator on the wall clock (no lockstep, no
                    use_sim_time): a slow machine then flies worse, not slower.
                    Default: lockstep simulated time (docs/SIMULATOR.md)
  --no-status       without the one-line live status
  --phone-host HOST where the phone page listens: 127.0.0.1 (default, this
                    machine only) or 0.0.0.0 (the network, so a phone can fly;
                    mobile browsers give motion sensors only to https pages:
                    add --phone-cert/--phone-key, docs/PHONE.md)
  --phone-port PORT its TCP port (default 8765, or the next free one up to 8785)
  --phone-cert FILE, --phone-key FILE
                    PEM certificate and key: serve the page over https/wss
  --no-phone        without the phone page (phone_bridge)
  --foxglove        live view in the Foxglove app: a WebSocket on 127.0.0.1
                    (ws://127.0.0.1:8790; import docs/foxglove/vaa.json)
  --foxglove-port PORT  its TCP port (default 8790)
  -h, --help        this text

The phone page's URL carries a pairing token drawn at every start (printed
in the banner, with a QR code when interactive); without it the page can
neither watch nor fly. Ctrl-C lands the vehicle first when it is airborne,
then stops everything. Headless, the exit code is non-zero when the simulator's referee judged the
flight unsafe (true tilt beyond 60 deg, or a ground contact outside a landing):
it says so in one line (`sim: referee: UNSAFE flight: ...`).
EOF
}

headless=0
scenario=hover
duration=""
record=""
script=""
params=""
status=1
realtime=0
phone=1
phone_host=127.0.0.1
phone_port=""
phone_cert=""
phone_key=""
foxglove=0
foxglove_port=8790
while [[ $# -gt 0 ]]; do
  case "$1" in
    --headless) headless=1; shift ;;
    --scenario) scenario="${2:?--scenario needs a name}"; shift 2 ;;
    --duration) duration="${2:?--duration needs seconds}"; shift 2 ;;
    --record) record="${2:?--record needs a directory}"; shift 2 ;;
    --script) script="${2:?--script needs a file}"; shift 2 ;;
    --params) params="${2:?--params needs a file}"; shift 2 ;;
    --no-status) status=0; shift ;;
    --realtime) realtime=1; shift ;;
    --no-phone) phone=0; shift ;;
    --foxglove) foxglove=1; shift ;;
    --foxglove-port) foxglove_port="${2:?--foxglove-port needs a port}"; shift 2 ;;
    --phone-host) phone_host="${2:?--phone-host needs an address}"; shift 2 ;;
    --phone-port) phone_port="${2:?--phone-port needs a port}"; shift 2 ;;
    --phone-cert) phone_cert="${2:?--phone-cert needs a file}"; shift 2 ;;
    --phone-key) phone_key="${2:?--phone-key needs a file}"; shift 2 ;;
    --list-scenarios) list=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "start.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

if [[ -n "$record" && -e "$record" ]]; then
  echo "start.sh: --record $record already exists; choose a new directory" >&2
  exit 2
fi
if [[ -n "$duration" ]] && ! [[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
  echo "start.sh: --duration must be a number of seconds, not '$duration'" >&2
  exit 2
fi

bash "$ROOT/scripts/setup.sh" >&2
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"

if [[ "${list:-0}" == 1 ]]; then
  exec vaa sim --list
fi
if ! python -c "import sys; from vaa_sim import scenario; scenario.load(sys.argv[1])" \
    "$scenario" 2>/dev/null; then
  echo "start.sh: unknown scenario '$scenario'; these exist:" >&2
  vaa sim --list >&2
  exit 2
fi
if [[ $headless == 1 && -z "$script" ]]; then
  script="$ROOT/flights/$scenario.txt"
  [[ -f "$script" ]] || script="$ROOT/flights/hover.txt"
fi
if [[ -n "$params" && ! -f "$params" ]]; then
  echo "start.sh: --params $params: no such file" >&2
  exit 2
fi
if [[ -n "$script" && ! -f "$script" ]]; then
  echo "start.sh: --script $script: no such file" >&2
  exit 2
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if [[ $phone == 1 ]]; then
  if [[ -n "$phone_port" ]] && ! [[ "$phone_port" =~ ^[0-9]+$ && "$phone_port" -le 65535 ]]; then
    echo "start.sh: --phone-port must be a TCP port 0-65535, not '$phone_port'" >&2
    exit 2
  fi
  if [[ -n "$phone_cert$phone_key" ]] && ! [[ -f "$phone_cert" && -f "$phone_key" ]]; then
    echo "start.sh: --phone-cert and --phone-key need two existing PEM files" >&2
    exit 2
  fi
  # a free port: the one asked for, or 8765 and up (another start.sh may hold 8765)
  if ! phone_port="$(python -m ground_station_fsm.phone_page free-port "$phone_host" \
                     ${phone_port:+--exact "$phone_port"})"; then
    exit 2
  fi
  # the pairing token: new at every start, readable by this user only, never a parameter value
  (umask 077; python -c 'import secrets; print(secrets.token_urlsafe(12))' >"$tmp/phone_token")
fi
if [[ $foxglove == 1 ]] && ! [[ "$foxglove_port" =~ ^[0-9]+$ && "$foxglove_port" -ge 1 \
                               && "$foxglove_port" -le 65535 ]]; then
  echo "start.sh: --foxglove-port must be a TCP port 1-65535, not '$foxglove_port'" >&2
  exit 2
fi
# the scenario reaches the sim node as a parameter; a user's --params file is merged over it
python - "$scenario" "$params" "$tmp/start.yaml" "$realtime" "$phone" "$phone_host" \
    "$phone_port" "$tmp/phone_token" "$phone_cert" "$phone_key" "$foxglove_port" \
    "$record" "$ROOT/ros2_ws/src/vaa_estimator/config/av_estimator_gps.yaml" \
    "$ROOT/graphs/gps_params.yaml" <<'PY'
import os, sys, yaml
from vaa_sim import scenario as scenarios
scenario, user, out, realtime = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == '1'
phone, host, port, token_file, cert, key = sys.argv[5:11]
merged = {'sim': {'ros__parameters': {'scenario': scenario}},
          'foxglove_bridge': {'ros__parameters': {'port': int(sys.argv[11])}}}

def merge(sections):
    for node, section in sections.items():
        merged.setdefault(node, {}).setdefault('ros__parameters', {}).update(
            (section or {}).get('ros__parameters', {}))

mocap = scenarios.load(scenario).sim.mocap
if mocap.ground_position == 'gps':   # no Vicon: GPS aiding, the GPS position at the ground
    for overlay in sys.argv[13:15]:  # the estimator's GNSS profile, then the graph's own
        with open(overlay, encoding='utf-8') as f:
            merge(yaml.safe_load(f))
    merged['mc_quat_pos_control']['ros__parameters']['gps_origin'] = list(mocap.gps_home)
    print(f'start.sh: scenario {scenario} has no Vicon: GPS velocity and position aiding '
          f'({sys.argv[13]}, {sys.argv[14]})', file=sys.stderr)
if phone == '1':
    merged['phone_bridge'] = {'ros__parameters': {
        'host': host, 'port': int(port), 'token_file': token_file,
        'tls_cert': os.path.abspath(cert) if cert else '',
        'tls_key': os.path.abspath(key) if key else ''}}
if sys.argv[12]:   # --record: the take-off waits until the recorder hears the FSM and vehicle
    merged.setdefault('ground_station_fsm', {'ros__parameters': {}})['ros__parameters'][
        'wait_for_recorder'] = 'rosbag2_recorder'
if realtime:   # free-running: the wall clock for every node, no /clock, no lockstep
    merged['sim']['ros__parameters'].update(lockstep=False, publish_clock=False)
    merged['/**'] = {'ros__parameters': {'use_sim_time': False}}
if user:
    with open(user, encoding='utf-8') as f:
        extra = yaml.safe_load(f) or {}
    if not isinstance(extra, dict):
        sys.exit(f'start.sh: --params {user}: expected node_name: {{ros__parameters: ...}}')
    merge(extra)
with open(out, 'w', encoding='utf-8') as f:
    yaml.safe_dump(merged, f)
PY

args=("$ROOT/graphs/sim.yaml" --params "$tmp/start.yaml")
[[ $status == 0 ]] && args+=(--skip status_line)
[[ $phone == 0 ]] && args+=(--skip phone_bridge)
[[ $foxglove == 1 ]] && args+=(--with foxglove_bridge)
[[ -n "$duration" ]] && args+=(--duration "$duration")
[[ -n "$record" ]] && args+=(--record "$record")
[[ -n "$script" ]] && args+=(--script "$script")

banner=(--scenario "$scenario")
[[ $realtime == 1 ]] && banner+=(--realtime)
[[ -n "$script" ]] && banner+=(--script "$script")
[[ -n "$record" ]] && banner+=(--record "$record")
if [[ $phone == 1 ]]; then
  banner+=(--phone-host "$phone_host" --phone-port "$phone_port"
           --phone-token-file "$tmp/phone_token")
  [[ -n "$phone_cert" ]] && banner+=(--phone-tls)
  [[ $headless == 0 ]] && banner+=(--phone-qr)
fi
python -m ground_station_fsm.banner "${banner[@]}" >&2

set +e
python "$ROOT/scripts/launch.py" "${args[@]}"
code=$?
set -e
if [[ -n "$record" && -d "$record" ]]; then
  echo "start.sh: bag in $record (ros2 bag info $record)" >&2
fi
exit $code
