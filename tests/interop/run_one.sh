#!/usr/bin/env bash
# By hand: one interop case in its own network namespace (what tests/interop.rs does).
#   tests/interop/run_one.sh test_cloud.py [NODE ARGS...]
# Needs tests/run.sh to have built the venv and the msgs package (target/ros-venv,
# target/sph_fluid_msgs) and `cargo build --release`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
export SPH_NODE_BIN="${SPH_NODE_BIN:-$ROOT/target/release/sph_fluid_node}"
export VENV="${VENV:-$ROOT/target/ros-venv}" MSGS="${MSGS:-$ROOT/target/sph_fluid_msgs/install}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 100 ))}"
exec unshare -n bash -c 'ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; exec "$0" "$@"' \
  "$ROOT/tests/interop/harness.sh" "$@"
