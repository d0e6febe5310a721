#!/usr/bin/env bash
# Interop harness: for each rclpy script, start a fresh Rust probe node and run the script
# against it, both inside one private network namespace that has only loopback (multicast
# routed on lo). Nothing leaves the namespace.
#
#   interop/run.sh [test_cloud.py ...]      (default: all interop/test_*.py)
#
# Env: VENV (rclpy venv, default /work/scratch/ros-venv), BIN (node binary, default
# target/debug/ros_probe), PROBE_POINTS (default 1000).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"

if [[ "${_PROBE_IN_NETNS:-}" != 1 ]]; then
  # Re-enter in a new network namespace: loopback only, multicast on lo.
  export _PROBE_IN_NETNS=1
  exec unshare -n bash -c 'ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; exec "$0" "$@"' "$0" "$@"
fi

VENV="${VENV:-/work/scratch/ros-venv}"
BIN="${BIN:-$ROOT/target/debug/ros_probe}"
PY="$VENV/bin/python"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PROBE_POINTS="${PROBE_POINTS:-1000}"
export PROBE_NODE=/sim/fluid
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d /tmp/probe-roslog.XXXXXX)}"
export PYTHONUNBUFFERED=1
# The project's interface package (built by interop/build_msgs.sh) for typed/raw FluidStats.
MSGS="${MSGS:-$ROOT/target/sph_fluid_msgs/install}"
if [[ -d "$MSGS" ]]; then
  export PYTHONPATH="$MSGS/lib/python3.11/site-packages${PYTHONPATH:+:$PYTHONPATH}"
  export LD_LIBRARY_PATH="$MSGS/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi

# Extra node arguments per script (app args, then --ros-args …).
node_args() {
  case "$1" in
    test_params.py) echo "--ros-args -p dfsph_max_iterations:=25 -p particle_spacing:=0.02 -p gravity:=[0,0,-9] --log-level info" ;;
    test_clock.py) echo "--publish-clock" ;;
    *) echo "" ;;
  esac
}

tests=("$@")
if [[ ${#tests[@]} -eq 0 ]]; then
  mapfile -t tests < <(cd "$HERE" && ls test_*.py)
fi

passed=0; failed=0; domain=$(( (RANDOM % 100) + 100 ))
for t in "${tests[@]}"; do
  domain=$((domain + 1))
  export ROS_DOMAIN_ID=$domain
  log="$(mktemp /tmp/probe-node.XXXXXX.log)"
  # shellcheck disable=SC2046
  "$BIN" --points "$PROBE_POINTS" --run-secs 120 $(node_args "$t") \
      --ros-args -r __node:=fluid -r __ns:=/sim >"$log" 2>&1 &
  node_pid=$!
  echo "=== $t (domain $domain, node pid $node_pid)"
  if (cd "$HERE" && timeout 90 "$PY" "$t"); then
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    echo "--- node log ($log):"; tail -n 30 "$log"
  fi
  kill "$node_pid" 2>/dev/null || true
  wait "$node_pid" 2>/dev/null || true
done
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
