#!/usr/bin/env bash
# Fly the headless figure-eight N times in a row and judge every flight from the
# simulator's truth: the soak test of a machine (issue 11's acceptance).
#
#   bash scripts/fly_repeat.sh                      # 20 flights, the first 10 with a CPU hog
#   bash scripts/fly_repeat.sh --flights 5 --hog 0 --out /tmp/soak
#
# Each flight is `scripts/start.sh --headless --scenario figure8 --record DIR/bagN`
# (its log in DIR/logN.txt), checked with ../shared/tools/flight_check.py when
# that tool is there, and summed up in one line: start.sh's exit code, the wall
# time, the flight check, the simulator's referee and lockstep lines. DIR/summary.txt
# gets the same lines and a last line `N of M flights exit 0 and safe`.
# Exit code: 0 when every flight exited 0 and was judged safe, 1 otherwise, 2 on bad usage.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
flights=20
hogs=10
out=""
usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --flights) flights="${2:?--flights needs a number}"; shift 2 ;;
    --hog) hogs="${2:?--hog needs a number}"; shift 2 ;;
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "fly_repeat.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for n in "$flights" "$hogs"; do
  [[ "$n" =~ ^[0-9]+$ ]] || { echo "fly_repeat.sh: '$n' is not a count" >&2; exit 2; }
done
out="${out:-$(mktemp -d /tmp/fly_repeat.XXXX)}"
if [[ -e "$out" && -n "$(ls -A "$out" 2>/dev/null)" ]]; then
  echo "fly_repeat.sh: --out $out is not empty; choose a new directory" >&2
  exit 2
fi
mkdir -p "$out"
bash "$ROOT/scripts/setup.sh" >&2 || exit 1
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
check="$ROOT/../shared/tools/flight_check.py"

hog=""
trap '[[ -n "$hog" ]] && kill "$hog" 2>/dev/null' EXIT
good=0
for i in $(seq 1 "$flights"); do
  label=idle
  if (( i <= hogs )); then
    python3 -c 'while True: pass' & hog=$!
    label=hog
  fi
  start=$(date +%s.%N)
  timeout 300 bash "$ROOT/scripts/start.sh" --headless --scenario figure8 \
    --record "$out/bag$i" >"$out/log$i.txt" 2>&1
  rc=$?
  wall=$(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" \
    "$start" "$(date +%s.%N)")
  [[ -n "$hog" ]] && { kill "$hog" 2>/dev/null; wait "$hog" 2>/dev/null; hog=""; }
  verdict="flight check: not run (no $check)"
  [[ -f "$check" ]] && verdict=$(python "$check" "$out/bag$i" 2>&1 | tail -1)
  referee=$(grep -o 'sim: referee: .*' "$out/log$i.txt" | tail -1)
  timing=$(grep -o 'sim: lockstep: .*\|sim: realtime: .*' "$out/log$i.txt" | tail -1)
  line="flight $i ($label): exit $rc, ${wall} s wall | $verdict | $referee | $timing"
  echo "$line" | tee -a "$out/summary.txt"
  # safe: exit 0, the referee's "safe flight", and the flight check's "ok" when it ran
  checked_ok=1
  [[ -f "$check" && "$verdict" != "flight check: ok:"* ]] && checked_ok=0
  if [[ $rc == 0 && "$referee" == *"safe flight"* && "$referee" != *UNSAFE* \
        && $checked_ok == 1 ]]; then
    good=$((good + 1))
  fi
done
echo "$good of $flights flights exit 0 and safe (logs and bags in $out)" | tee -a "$out/summary.txt"
[[ $good == "$flights" ]]
