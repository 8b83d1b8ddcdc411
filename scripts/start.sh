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
                        [--list-scenarios]

Starts the simulated vehicle and the flight stack (sim, radio_link,
mc_quat_pos_control, av_estimator, mc_att_vel_controller, ground_station_fsm,
status_line) with scripts/launch.py, after `scripts/setup.sh` if anything
needs building.

  --scenario NAME   simulator scenario (wind, vehicle, faults; `--list-scenarios`);
                    default hover. Its `mission` is for batch runs (`vaa sim`):
                    live, the ground-station FSM flies.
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
  -h, --help        this text

Ctrl-C lands the vehicle first when it is airborne, then stops everything.
Headless, the exit code is non-zero when the simulator's referee judged the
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
# the scenario reaches the sim node as a parameter; a user's --params file is merged over it
python - "$scenario" "$params" "$tmp/start.yaml" "$realtime" <<'PY'
import sys, yaml
scenario, user, out, realtime = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == '1'
merged = {'sim': {'ros__parameters': {'scenario': scenario}}}
if realtime:   # free-running: the wall clock for every node, no /clock, no lockstep
    merged['sim']['ros__parameters'].update(lockstep=False, publish_clock=False)
    merged['/**'] = {'ros__parameters': {'use_sim_time': False}}
if user:
    with open(user, encoding='utf-8') as f:
        extra = yaml.safe_load(f) or {}
    if not isinstance(extra, dict):
        sys.exit(f'start.sh: --params {user}: expected node_name: {{ros__parameters: ...}}')
    for node, section in extra.items():
        merged.setdefault(node, {}).setdefault('ros__parameters', {}).update(
            (section or {}).get('ros__parameters', {}))
with open(out, 'w', encoding='utf-8') as f:
    yaml.safe_dump(merged, f)
PY

args=("$ROOT/graphs/sim.yaml" --params "$tmp/start.yaml")
[[ $status == 0 ]] && args+=(--skip status_line)
[[ -n "$duration" ]] && args+=(--duration "$duration")
[[ -n "$record" ]] && args+=(--record "$record")
[[ -n "$script" ]] && args+=(--script "$script")

python -m ground_station_fsm.banner --scenario "$scenario" \
  $([[ $realtime == 1 ]] && echo --realtime) \
  ${script:+--script "$script"} ${record:+--record "$record"} >&2

set +e
python "$ROOT/scripts/launch.py" "${args[@]}"
code=$?
set -e
if [[ -n "$record" && -d "$record" ]]; then
  echo "start.sh: bag in $record (ros2 bag info $record)" >&2
fi
exit $code
