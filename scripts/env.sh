# Source me (bash):  source scripts/env.sh
# Activates the project's environment in the current shell: the .venv made by
# scripts/setup.sh, ROS 2 Jazzy (pip wheels or /opt/ros/jazzy, whichever
# setup.sh used), the built workspace ros2_ws/install, and the project's
# command-line tools (scripts/bin: vaa) on PATH.
# Deliberately no `set -e` here: this file runs inside your shell.

_vaa_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -x "$_vaa_repo/.venv/bin/python" || ! -f "$_vaa_repo/ros2_ws/install/setup.bash" ]]; then
  echo "env.sh: the workspace is not built yet; run: bash scripts/setup.sh" >&2
  unset _vaa_repo
  return 1 2>/dev/null || exit 1
fi
# The ROS setup files read unset variables; allow that even under `set -u`.
case "$-" in *u*) _vaa_nounset=1; set +u ;; *) _vaa_nounset=0 ;; esac
_vaa_mode="$(cat "$_vaa_repo/.venv/vaa-ros-mode" 2>/dev/null || echo pip)"
if [[ "$_vaa_mode" == system ]]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
# shellcheck disable=SC1091
source "$_vaa_repo/.venv/bin/activate"
if [[ "$_vaa_mode" == pip ]]; then
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
  case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
fi
# shellcheck disable=SC1091
source "$_vaa_repo/ros2_ws/install/setup.bash"
case ":$PATH:" in *":$_vaa_repo/scripts/bin:"*) ;; *) export PATH="$_vaa_repo/scripts/bin:$PATH" ;; esac
export VAA_REPO="$_vaa_repo"
[[ "$_vaa_nounset" == 1 ]] && set -u
unset _vaa_repo _vaa_mode _vaa_nounset
