#!/usr/bin/env bash
# Build the sph_fluid_msgs interface package (msg/) with ament_cmake + rosidl from the PyPI ROS
# wheels in $VENV, install it under $OUT. Idempotent: rebuilds only when a source file is newer
# than the install stamp. Prints the env to use it.
#   [VENV=target/ros-venv] [OUT=target/sph_fluid_msgs] tests/interop/build_msgs.sh
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="${VENV:-$ROOT/target/ros-venv}"
OUT="${OUT:-$ROOT/target/sph_fluid_msgs}"
SRC="${SRC:-$ROOT/msg}"
mkdir -p "$OUT"; OUT="$(cd "$OUT" && pwd)"
stamp="$OUT/install/.stamp"
if [[ -f "$stamp" ]] && [[ -z "$(find "$SRC" -newer "$stamp" -type f)" ]]; then
  echo "sph_fluid_msgs up to date in $OUT/install"; exit 0
fi
# The wheels' CMake exports name the wheel builder's Python/numpy include dirs; point them at ours.
PYINC="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NPINC="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
grep -rlZ "/opt/python/cp311-cp311/" "$VENV/share" --include='*.cmake' 2>/dev/null | xargs -0r sed -i \
  -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g" \
  -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" || true
rm -rf "$OUT/build" "$OUT/install"
export AMENT_PREFIX_PATH="$VENV"   # ament_index_get_resources (typesupport discovery) reads this
cmake -S "$SRC" -B "$OUT/build" -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$OUT/install" \
  -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF >"$OUT/configure.log" 2>&1 \
  || { tail -n 40 "$OUT/configure.log"; exit 1; }
cmake --build "$OUT/build" -j2 >"$OUT/build.log" 2>&1 || { tail -n 40 "$OUT/build.log"; exit 1; }
cmake --install "$OUT/build" >"$OUT/install.log" 2>&1
touch "$stamp"
echo "built sph_fluid_msgs into $OUT/install"
echo "use: PYTHONPATH=$OUT/install/lib/python3.11/site-packages LD_LIBRARY_PATH=$OUT/install/lib"
