#!/usr/bin/env bash
# Run every test of the project and end with one line "N passed, N failed".
#
#   bash scripts/test.sh          # setup if needed, then all stages
#
# Stages (each one's JUnit XML goes to test-results/<stage>/):
#   colcon  colcon test + colcon test-result --verbose (the packages' test/ folders)
#   batch   pytest tests/batch/ (offline end to end: simulate, replay, score; no DDS graph)
#   tests   pytest tests/ (wiring and live end-to-end tests, real processes)
#   lint    ruff check (configured in pyproject.toml), counted as one check
# colcon and batch are pure computation: they run in the background at nice 19 while the
# live tests run, on the CPU the live graphs leave idle.
# Installs Debian's chromium (apt, as root) when missing: the phone page tests drive it.
# Exit status is non-zero if anything failed or if no test ran.
set -uo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO" || exit 1
RESULTS="$REPO/test-results"

bash "$REPO/scripts/setup.sh" || { echo "test.sh: setup failed"; echo "0 passed, 1 failed"; exit 1; }
# shellcheck disable=SC1091
source "$REPO/scripts/env.sh" || { echo "0 passed, 1 failed"; exit 1; }

rm -rf "$RESULTS"
mkdir -p "$RESULTS/colcon" "$RESULTS/batch" "$RESULTS/tests" "$RESULTS/lint"
# Tests get a private DDS domain so they never talk to a graph the user is running.
# 200-229, apart from the per-test domains (100-199, tests/domains.py; Fast DDS ports end at 232)
export ROS_DOMAIN_ID="${VAA_TEST_DOMAIN_ID:-$(( (RANDOM % 30) + 200 ))}"
echo "test: ROS_DOMAIN_ID=$ROS_DOMAIN_ID"

# The phone page and report tests drive Debian's Chromium with Playwright (tests/browser.py):
# install it when it is missing (as root or with password-less sudo; Playwright never
# downloads a browser).
install_chromium() {
  local sudo=()
  [[ $(id -u) -ne 0 ]] && sudo=(sudo -n)
  local apt=("${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get)
  "${apt[@]}" install -y --no-install-recommends chromium ||
    { "${apt[@]}" update && "${apt[@]}" install -y --no-install-recommends chromium; }
}
if [[ -z "${VAA_CHROMIUM:-}" ]] && ! command -v chromium >/dev/null 2>&1; then
  echo "test: installing Debian's chromium for the browser tests (log: .logs/apt-chromium.log)"
  install_chromium >"$REPO/.logs/apt-chromium.log" 2>&1 ||
    echo "test: chromium could not be installed: the browser tests will fail (see the log)"
fi

# The pure stages (colcon: the packages' tests; batch: tests/batch) run in the background at
# nice 19 while the live tests run in the foreground: pure computation with no DDS graph and
# no rate checks (one lenient wall-clock bound: vaa_ros2cli's StopFlag test, < 2 s for a
# 50 ms timer), they take mostly the CPU the live graphs leave idle, and a live graph keeps
# the priority a user's graph would have.
colcon_stage() {
  cd "$REPO/ros2_ws" || return 1
  # vaa_tools (the longest tests) in a colcon run of its own beside the others: colcon starts
  # a package's tests only after its dependencies' tests, which these tests do not need.
  colcon --log-base log/test-vaa_tools test --packages-select vaa_tools \
    --test-result-base "$RESULTS/colcon" --event-handlers console_cohesion+ \
    >"$REPO/.logs/colcon-test-vaa_tools.log" 2>&1 &
  local tools=$!
  colcon test --packages-skip vaa_tools --test-result-base "$RESULTS/colcon" \
    --event-handlers console_cohesion+ >"$REPO/.logs/colcon-test.log" 2>&1
  local rest_rc=$?
  wait "$tools"
  local tools_rc=$?
  (( rest_rc == 0 && tools_rc == 0 ))
}
batch_stage() {
  python -m pytest "$REPO/tests/batch" -p no:cacheprovider -n 2 --dist loadfile \
    --junitxml="$RESULTS/batch/pytest.xml" -q >"$REPO/.logs/pytest-batch.log" 2>&1
}
echo "test: [colcon] colcon test, in the background at nice 19 (log: .logs/colcon-test*.log)"
( renice -n 19 -p "$BASHPID" >/dev/null; colcon_stage ) &
colcon_pid=$!
echo "test: [batch] pytest tests/batch, in the background at nice 19 (log: .logs/pytest-batch.log)"
( renice -n 19 -p "$BASHPID" >/dev/null; batch_stage ) &
batch_pid=$!

echo "test: [tests] pytest tests/"
python -m pytest "$REPO/tests" --ignore="$REPO/tests/batch" -p no:cacheprovider \
  --junitxml="$RESULTS/tests/pytest.xml" -q
tests_rc=$?

echo "test: [colcon] colcon test-result"
wait "$colcon_pid"
colcon_rc=$?
if [[ $colcon_rc -ne 0 ]]; then
  tail -n 40 "$REPO/.logs/colcon-test.log" "$REPO/.logs/colcon-test-vaa_tools.log"
fi
(cd "$REPO/ros2_ws" && colcon test-result --test-result-base "$RESULTS/colcon" --verbose)
result_rc=$?
[[ $colcon_rc -eq 0 ]] && colcon_rc=$result_rc

echo "test: [batch] pytest tests/batch"
wait "$batch_pid"
batch_rc=$?
if [[ $batch_rc -eq 0 ]]; then tail -n 1 "$REPO/.logs/pytest-batch.log"; else cat "$REPO/.logs/pytest-batch.log"; fi

echo "test: [lint] ruff check"
ruff check "$REPO" >"$RESULTS/lint/ruff.txt" 2>&1
lint_rc=$?
cat "$RESULTS/lint/ruff.txt"
python - "$lint_rc" "$RESULTS/lint/ruff.txt" >"$RESULTS/lint/ruff.xml" <<'EOF'
import sys
from xml.sax.saxutils import escape
rc, report = int(sys.argv[1]), open(sys.argv[2], encoding='utf-8').read()
failure = '' if rc == 0 else f'<failure message="ruff found problems">{escape(report)}</failure>'
print(f'<testsuite name="lint"><testcase classname="lint" name="ruff check">{failure}</testcase></testsuite>')
EOF

echo "test: summary"
python "$REPO/scripts/lib/summarize_results.py" "$RESULTS" \
  --stage "colcon=$colcon_rc" --stage "batch=$batch_rc" --stage "tests=$tests_rc" \
  --stage "lint=$lint_rc"
