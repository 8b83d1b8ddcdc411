#!/usr/bin/env bash
# Measure line coverage of the project's packages (ros2_ws/src/*/<pkg>) by the tests.
#
#   bash scripts/coverage.sh                  # both stages, in-process only
#   bash scripts/coverage.sh --subprocess     # also measure the node/CLI subprocesses
#   bash scripts/coverage.sh --stage tests    # only pytest tests/ (or: --stage packages)
#   bash scripts/coverage.sh -- -x            # extra arguments for every pytest run
#
# Stages: "packages" runs pytest --cov on each package's test/ folder (what colcon test
# runs), "tests" runs pytest --cov on tests/; the data are combined and reported as the
# total and one line per package, then per file (coverage-results/report.txt).
# --subprocess sets coverage's `patch = subprocess`: every Python child (nodes, CLIs)
# is measured too, slower. Needs a built workspace (scripts/setup.sh). Exit status is
# pytest's (non-zero if a test failed); the report is written either way.
set -uo pipefail

usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; }
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SUBPROCESS=0
STAGE=all
EXTRA=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --subprocess) SUBPROCESS=1 ;;
    --stage) STAGE="${2:?--stage needs packages, tests or all}"; shift ;;
    --) shift; EXTRA=("$@"); break ;;
    *) echo "coverage.sh: unknown argument $1" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
case "$STAGE" in packages|tests|all) ;; *) echo "coverage.sh: bad --stage $STAGE" >&2; exit 2 ;; esac

cd "$REPO" || exit 1
# shellcheck disable=SC1091
source "$REPO/scripts/env.sh" || exit 1
# 200-229, apart from the per-test domains (100-199, tests/domains.py; Fast DDS ports end at 232)
export ROS_DOMAIN_ID="${VAA_TEST_DOMAIN_ID:-$(( (RANDOM % 30) + 200 ))}"

OUT="$REPO/coverage-results"
rm -rf "$OUT"
mkdir -p "$OUT"
# The measured source: every Python package of ros2_ws/src (vaa_msgs is generated, left out).
SOURCES=()
for pkg in "$REPO"/ros2_ws/src/*/; do
  name="$(basename "$pkg")"
  [[ -f "$pkg/$name/__init__.py" ]] && SOURCES+=("$pkg$name")
done
RC="$OUT/coveragerc"
{
  echo "[run]"
  echo "data_file = $OUT/.coverage"
  echo "parallel = true"
  echo "sigterm = true"
  echo "source ="
  for s in "${SOURCES[@]}"; do echo "    $s"; done
  [[ $SUBPROCESS == 1 ]] && echo "patch = subprocess"
  echo "[report]"
  echo "precision = 1"
} >"$RC"
export COVERAGE_RCFILE="$RC"

rc=0
if [[ $STAGE == all || $STAGE == packages ]]; then
  for pkg in "${SOURCES[@]}"; do
    dir="$(dirname "$pkg")"
    [[ -d "$dir/test" ]] || continue
    echo "coverage: [packages] $(basename "$dir")"
    # Like colcon test: pytest inside the package, on its test/ folder.
    (cd "$dir" && python -m pytest test -q -p no:cacheprovider --cov --cov-append --cov-config="$RC" \
      --cov-report= --junitxml="$OUT/packages-$(basename "$dir").xml" "${EXTRA[@]}") || rc=1
  done
fi
if [[ $STAGE == all || $STAGE == tests ]]; then
  echo "coverage: [tests] pytest tests/"
  python -m pytest "$REPO/tests" -q -p no:cacheprovider --cov --cov-append --cov-config="$RC" \
    --cov-report= --junitxml="$OUT/tests.xml" "${EXTRA[@]}" || rc=1
fi

coverage combine --rcfile="$RC" -q "$OUT" >/dev/null 2>&1 || true
coverage json --rcfile="$RC" -q -o "$OUT/coverage.json" || exit 1
coverage report --rcfile="$RC" >"$OUT/report.txt"
python - "$OUT/coverage.json" "$REPO/ros2_ws/src" <<'EOF' | tee "$OUT/summary.txt"
import json
import sys
from pathlib import Path

data, src = json.load(open(sys.argv[1])), Path(sys.argv[2])
packages = {}
for name, f in data['files'].items():
    pkg = Path(name).resolve().relative_to(src).parts[0]
    total = packages.setdefault(pkg, [0, 0])
    total[0] += f['summary']['covered_lines']
    total[1] += f['summary']['num_statements']
print(f'{"package":22s} {"stmts":>7s} {"miss":>7s} {"cover":>7s}')
for pkg, (hit, n) in sorted(packages.items()):
    print(f'{pkg:22s} {n:7d} {n - hit:7d} {100 * hit / max(n, 1):6.1f}%')
t = data['totals']
print(f'{"TOTAL":22s} {t["num_statements"]:7d} {t["missing_lines"]:7d} '
      f'{t["percent_covered"]:6.1f}%')
EOF
echo "coverage: per file in $OUT/report.txt"
exit $rc
