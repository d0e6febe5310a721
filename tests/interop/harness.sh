#!/usr/bin/env bash
# One interop case: start the node, run one rclpy script against it, stop the node, judge.
# Runs INSIDE a private network namespace (loopback only, multicast routed on lo); the callers
# (tests/interop.rs, or tests/interop/run_one.sh by hand) create it with `unshare -n`.
#
#   harness.sh SCRIPT.py [NODE ARGS...]
#
# Env: SPH_NODE_BIN (the node binary), VENV (rclpy venv), MSGS (built sph_fluid_msgs install
# prefix), ROS_DOMAIN_ID (one per case), SPH_NODE (the node's fully qualified name the script
# talks to; default /sph_fluid). The script gets NODE_PID and NODE_LOG, may stop the node itself
# (SIGTERM) and must exit 0. The case fails if the script fails or times out, or if the node
# log shows a panic.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
script="$1"; shift
if ! ip -o link show lo | grep -q 'UP'; then
  echo "harness: lo is down: run me inside 'unshare -n' with lo up" >&2; exit 2
fi
if ip -o -4 addr show | grep -v ' lo ' | grep -q inet; then
  echo "harness: refusing to run outside a loopback-only network namespace" >&2; exit 2
fi
: "${SPH_NODE_BIN:?}" "${VENV:?}" "${MSGS:?}" "${ROS_DOMAIN_ID:?}"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export SPH_NODE="${SPH_NODE:-/sph_fluid}"
export PYTHONUNBUFFERED=1
export PYTHONPATH="$HERE:$MSGS/lib/python3.11/site-packages${PYTHONPATH:+:$PYTHONPATH}"
export LD_LIBRARY_PATH="$MSGS/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
work="$(mktemp -d /tmp/sph-interop.XXXXXX)"
export ROS_LOG_DIR="$work/roslog" SPH_WORK="$work"
export NODE_LOG="$work/node.log"
# Node args may name $SPH_WORK (e.g. a bag directory); expand it here.
args=()
for a in "$@"; do args+=("${a//\$SPH_WORK/$work}"); done
"$SPH_NODE_BIN" "${args[@]}" >"$NODE_LOG" 2>&1 &
export NODE_PID=$!
echo "=== $(basename "$script") (domain $ROS_DOMAIN_ID, node pid $NODE_PID: ${args[*]})"
rc=0
timeout 150 "$VENV/bin/python" "$HERE/$script" || rc=$?
if kill -0 "$NODE_PID" 2>/dev/null; then
  kill -TERM "$NODE_PID" 2>/dev/null || true
  for _ in $(seq 50); do kill -0 "$NODE_PID" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$NODE_PID" 2>/dev/null || true
fi
wait "$NODE_PID" 2>/dev/null || true
if grep -q "panicked" "$NODE_LOG"; then
  echo "FAIL node panicked"; rc=1
fi
if [[ $rc -ne 0 ]]; then
  echo "--- node log ($NODE_LOG):"; tail -n 40 "$NODE_LOG"
fi
exit $rc
