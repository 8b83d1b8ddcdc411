#!/usr/bin/env bash
# Build the VAA workspace from nothing; safe to run again (it only redoes
# what changed). See README.md and docs/DEVELOPING.md.
#
#   bash scripts/setup.sh            # pip route (default): .venv + ROS 2 wheels
#   VAA_ROS=system bash scripts/setup.sh   # use /opt/ros/jazzy and its colcon
#
# Environment:
#   VAA_ROS      pip | system | auto (default auto: system when
#                /opt/ros/jazzy/setup.bash exists, else pip)
#   VAA_PYTHON   interpreter for the pip route (default python3.11)
#   VAA_FORCE    1 = reinstall requirements and rebuild even if nothing changed
#   VAA_INSTALLER uv | pip (default uv, pinned; pip is the fallback)
#   VAA_MSGS_CPP 1 = also generate vaa_msgs' C++ headers and type supports (default 0:
#                the stack is Python; C and Python build in about half the time)
set -euo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
WS="$REPO/ros2_ws"
LOG_DIR="$REPO/.logs"
mkdir -p "$LOG_DIR"
START=$SECONDS

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

# Run a command with its output in a log file; on failure show the tail and stop.
run_logged() {
  local what="$1" log="$2"; shift 2
  if ! "$@" >"$log" 2>&1; then
    tail -n 25 "$log" >&2
    die "$what failed (full log: $log)"
  fi
}

hash_files() { cat "$@" | sha256sum | cut -d' ' -f1; }

mode="${VAA_ROS:-auto}"
if [[ "$mode" == auto ]]; then
  if [[ -f /opt/ros/jazzy/setup.bash ]]; then mode=system; else mode=pip; fi
fi
[[ "$mode" == pip || "$mode" == system ]] || die "VAA_ROS must be pip, system or auto (got '$mode')"

# ---------------------------------------------------------------- Python + ROS
if [[ "$mode" == pip ]]; then
  py="${VAA_PYTHON:-python3.11}"
  command -v "$py" >/dev/null 2>&1 || die "$py not found (the ROS 2 wheels need CPython 3.11)"
  if [[ ! -x "$VENV/bin/python" ]]; then
    say "creating $VENV with $($py --version 2>&1)"
    run_logged "venv creation" "$LOG_DIR/venv.log" "$py" -m venv "$VENV"
  fi
  deps_hash="pip-$(hash_files "$REPO/requirements/ros-jazzy.txt" "$REPO/requirements/python.txt")"
  reqs=(-r "$REPO/requirements/ros-jazzy.txt" -r "$REPO/requirements/python.txt")
else
  [[ -f /opt/ros/jazzy/setup.bash ]] || die "VAA_ROS=system but /opt/ros/jazzy/setup.bash does not exist"
  # shellcheck disable=SC1091
  set +u; source /opt/ros/jazzy/setup.bash; set -u
  command -v colcon >/dev/null 2>&1 || die "VAA_ROS=system needs colcon (apt install python3-colcon-common-extensions)"
  if [[ ! -x "$VENV/bin/python" ]]; then
    say "creating $VENV on the system python (with system site-packages for rclpy)"
    run_logged "venv creation" "$LOG_DIR/venv.log" python3 -m venv --system-site-packages "$VENV"
  fi
  deps_hash="system-$(hash_files "$REPO/requirements/python-system.txt")"
  reqs=(-r "$REPO/requirements/python-system.txt")
fi
echo "$mode" >"$VENV/vaa-ros-mode"

# uv (pinned) installs the same pinned wheels as pip, resolved the same way: 17-24 s for a
# clean venv on the 2-core build machine (uv itself included) against 62 s with pip
# (.logs/pip.log times of clean-clone runs); pip stays the fallback (and VAA_INSTALLER=pip).
UV_VERSION=0.13.8
install_requirements() {
  if [[ "${VAA_INSTALLER:-uv}" == uv ]] &&
     "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q \
       "uv==$UV_VERSION" && "$VENV/bin/python" -m uv --version; then
    # --system-certs: the system's CA store (a registry proxy's CA lives there, as for pip).
    # --link-mode copy: uv's default hard-links files from its cache, and the CMake fix-up
    # below edits installed files in place: it would edit the cache, and so every other venv
    # installed from it (seen: a second clone's CMake files named the first clone's venv).
    # --compile-bytecode: pip writes the .pyc files, uv only when asked; without them every
    # process compiles what it imports (numpy, rclpy: +0.25 s a start), since this machine
    # sets PYTHONDONTWRITEBYTECODE=1 and nothing is ever cached.
    "$VENV/bin/python" -m uv pip install --python "$VENV/bin/python" --system-certs \
      --link-mode copy --compile-bytecode "${reqs[@]}" && return 0
    echo "uv failed: installing with pip instead"
  fi
  "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input "${reqs[@]}"
}

if [[ "${VAA_FORCE:-0}" == 1 || "$(cat "$VENV/vaa-deps.sha" 2>/dev/null)" != "$deps_hash" ]]; then
  say "installing pinned requirements ($mode route; log: $LOG_DIR/pip.log)"
  run_logged "installing the requirements" "$LOG_DIR/pip.log" install_requirements
  echo "$deps_hash" >"$VENV/vaa-deps.sha"
else
  say "requirements up to date"
fi

if [[ "$mode" == pip ]]; then
  # The wheels' CMake exports name include paths of their build container;
  # rewrite them to this machine's (scripts/lib/fix_wheel_cmake_paths.py says why).
  run_logged "CMake path fix-up" "$LOG_DIR/cmake-fix.log" \
    "$VENV/bin/python" "$REPO/scripts/lib/fix_wheel_cmake_paths.py" "$VENV"
  [[ -s "$LOG_DIR/cmake-fix.log" ]] && say "$(cat "$LOG_DIR/cmake-fix.log")"
  export VIRTUAL_ENV="$VENV"
  export PATH="$VENV/bin:$PATH"
  export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  colcon="$VENV/bin/colcon"
else
  export PATH="$VENV/bin:$PATH"
  colcon="$(command -v colcon)"
fi

# ---------------------------------------------------------------- colcon build
# Rebuild only when a source file, the requirements or the mode changed.
msgs_cpp=OFF
[[ "${VAA_MSGS_CPP:-0}" == 1 ]] && msgs_cpp=ON
src_hash="$( (echo "$deps_hash msgs_cpp=$msgs_cpp"; cd "$WS" && find src -type f -not -path '*/__pycache__/*' \
  -not -name '*.pyc' -print0 | sort -z | xargs -0 sha256sum) | sha256sum | cut -d' ' -f1)"
stamp="$WS/install/vaa-build.sha"
if [[ "${VAA_FORCE:-0}" != 1 && -f "$WS/install/setup.bash" && "$(cat "$stamp" 2>/dev/null)" == "$src_hash" ]]; then
  say "workspace up to date (ros2_ws/install)"
else
  say "colcon build (log: $LOG_DIR/colcon-build.log)"
  (
    cd "$WS"
    run_logged "colcon build" "$LOG_DIR/colcon-build.log" \
      "$colcon" build --symlink-install --event-handlers console_cohesion+ \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      -DVAA_MSGS_CPP="$msgs_cpp"
  )
  echo "$src_hash" >"$stamp"
  say "built $(grep -c '^Finished <<<' "$LOG_DIR/colcon-build.log" || true) packages"
fi

# Byte-compile the project's own Python (the symlinked sources and the tests' helpers): with
# PYTHONDONTWRITEBYTECODE=1 (set on this machine) no process would ever cache its imports,
# and each node, tool and test process would compile them again. Stale files are harmless
# (Python checks each .pyc against its source); __pycache__ is ignored by git and the hash.
"$VENV/bin/python" -m compileall -q -j 0 "$WS/src" "$REPO/tests" "$REPO/scripts" >/dev/null ||
  say "warning: byte-compiling ros2_ws/src failed (everything still runs, only slower)"

say "done in $((SECONDS - START)) s; now: source scripts/env.sh"
