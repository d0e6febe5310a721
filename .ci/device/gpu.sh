#!/usr/bin/env bash
# The GPU benchmarks of issue 5, run on the device machine in the repository root with
# `carry: [".gl", ".bench"]` (made by .ci/device/prepare.sh). Results go under $OUT.
#
#   bash .ci/device/gpu.sh stress skip     # 200 stress cases (8 shards at once), both skip tables
#   bash .ci/device/gpu.sh pareto node     # GPU pareto rows at a/dp 10, 20; a 15 s node run
#   bash .ci/device/gpu.sh ab              # `scale` at 1M, this commit against .bench/sph_bench_base
#   AB_SOLVERS=dfsph AB_LINEAR=twolevel AB_SIZES=100000,300000 bash .ci/device/gpu.sh ab
#   bash .ci/device/gpu.sh hydro           # the resting tank on the GPU at H/dp = 24 and 48, 2 s
#   bash .ci/device/gpu.sh dam             # the dam break on the GPU at a/dp = 40
#   DAM_RES="20 40 80" DAM_FIXED_NU=1 bash .ci/device/gpu.sh dam   # and at a fixed viscosity
#   DAM_RES="56 64 72 80" DAM_LINEAR="twolevel jacobi" bash .ci/device/gpu.sh dam
#   bash .ci/device/gpu.sh developed       # DFSPH and WCSPH at 100k and 1M, a dam break from 0.3 s
#   HYDRO_SOLVERS=twolevel bash .ci/device/gpu.sh hydro      # the two-level solve on the GPU
#   HYDRO_SOLVERS=twolevel HYDRO_RES=48 HYDRO_SETTLE=1 bash .ci/device/gpu.sh hydro  # settled first
#   DEV_SOLVERS=dfsph DEV_LINEAR=twolevel bash .ci/device/gpu.sh developed
#
# Parts run in the order given, each under its own timeout (STRESS_T, SKIP_T, PARETO_T in
# seconds), and each writes its files as it finishes, so a run cut short keeps what it did:
# they come back packed in $OUT/results.tgz (`tar -xzf results.tgz` here).
# Dry run here: OUT=/tmp/o SKIP_DEBS=1 STRESS_T=20 SKIP_T=20 PARETO_T=20 bash .ci/device/gpu.sh …
set -u
# SKIP_DEBS=1: a dry run on a machine that has its own loader (e.g. lavapipe here).
if [ "${SKIP_DEBS:-0}" != 1 ]; then
    for f in .gl/*.deb; do dpkg -x "$f" / >/dev/null 2>&1; done
    ldconfig
fi
export WGPU_BACKEND=vulkan XDG_RUNTIME_DIR=/tmp/xdg
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
B=.bench/sph_bench
L=$OUT/log.txt
# the device returns at most 8 files: each run writes into $W, and after every part $W is packed
# into $OUT/results.tgz (beside log.txt and gpu.txt), so a call cut short keeps what it did
W=${WORK:-/tmp/gpu_work}
mkdir -p "$W"
pack() { tar -czf "$OUT/results.tgz" -C "$W" .; }
t0=$(date +%s)
stamp() { echo "[$(($(date +%s) - t0)) s] $*" | tee -a "$L"; }
stamp "start $(date -u) at $(cat .bench/commit.txt 2>/dev/null)"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/gpu.txt" 2>&1
tee -a "$L" < "$OUT/gpu.txt"
for part in "$@"; do
    case $part in
    stress)
        # 8 shards of 25 cases (seeds 1..200): a shard cut short by its timeout loses only its own
        for s in 1 26 51 76 101 126 151 176; do
            (timeout "${STRESS_T:-120}" $B stress --backend gpu --cases 25 --seed $s --json \
                > "$W/stress_gpu_$s.json" 2> "$W/stress_gpu_$s.err"
             echo "rc=$?" >> "$W/stress_gpu_$s.err") &
        done
        wait
        stamp "stress done"; tail -qn 2 "$W"/stress_gpu_*.err | tee -a "$L" ;;
    skip)
        # solver:steps per round (a DFSPH step costs several WCSPH steps)
        for run in wcsph:10 dfsph:5; do
            solver=${run%%:*}
            timeout "${SKIP_T:-70}" $B scale --backend gpu --skip --sizes 1000000 \
                --solver "$solver" --steps "${run##*:}" --rounds 15 --json \
                > "$W/skip_gpu_$solver.jsonl" 2> "$W/skip_gpu_$solver.err"
            stamp "skip $solver rc=$?"
        done ;;
    pareto)
        timeout "${PARETO_T:-150}" $B pareto --backend gpu --resolutions 10,20 --json \
            --out "$W/pareto" > "$W/pareto_gpu.jsonl" 2> "$W/pareto_gpu.err"
        stamp "pareto rc=$?" ;;
    node)
        # DDS stays inside a private network namespace, on loopback only.
        unshare -n bash -c 'ip link set lo up; ip link set lo multicast on;
            ip route add 224.0.0.0/4 dev lo 2>/dev/null;
            ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST timeout 40 .bench/sph_fluid_node --run-secs 15' \
            > "$W/node_auto.log" 2>&1
        stamp "node rc=$?"; tail -n 5 "$W/node_auto.log" | tee -a "$L" ;;
    ab)
        # the same scale rows from two binaries, alternated (a change that must not cost time);
        # AB_SIZES, AB_SOLVERS, AB_STEPS, AB_ROUNDS (defaults 1000000, wcsph dfsph, 30, 3) and
        # AB_LINEAR (DFSPH's linear solver, e.g. twolevel) choose the rows
        for r in $(seq "${AB_ROUNDS:-3}"); do
            for which in base new; do
                bin=$B; [ "$which" = base ] && bin=.bench/sph_bench_base
                # both from rest: a binary that knows --from would time a developed flow
                from=""; $bin scale --help | grep -q -- --from && from="--from 0"
                for solver in ${AB_SOLVERS:-wcsph dfsph}; do
                    timeout "${AB_T:-60}" $bin scale --backend gpu --sizes "${AB_SIZES:-1000000}" \
                        --solver "$solver" --steps "${AB_STEPS:-30}" $from \
                        ${AB_LINEAR:+--linear-solver $AB_LINEAR} --json \
                        >> "$W/ab_$which.jsonl" 2>> "$W/ab.err"
                    stamp "ab $which $solver rc=$?"
                done
            done
            stamp "ab round $r"
        done ;;
    hydro)
        # DFSPH's accuracy at resolution (issue 13): one JSON object per run, cap hits included;
        # HYDRO_SOLVERS: the dfsph_linear_solver values to run (default jacobi); HYDRO_RES the
        # resolutions (default 24 48); HYDRO_DUR the simulated seconds (default 2); HYDRO_SETTLE a
        # settle_time in seconds (default none; the files then end in _settle<s>)
        for solver in ${HYDRO_SOLVERS:-jacobi}; do
            for res in ${HYDRO_RES:-24 48}; do
                f="$W/hydro_gpu_${solver}_$res${HYDRO_SETTLE:+_settle$HYDRO_SETTLE}"
                timeout "${HYDRO_T:-240}" $B validate hydrostatic --backend gpu --resolution $res \
                    --duration "${HYDRO_DUR:-2}" --set dfsph_linear_solver=$solver \
                    ${HYDRO_SETTLE:+--set settle_time=$HYDRO_SETTLE} --json > "$f.json" 2> "$f.err"
                stamp "hydro $solver $res rc=$?"; cat "$f.json" | tee -a "$L"; echo | tee -a "$L"
            done
        done ;;
    dam)
        # the dam break on the GPU (issue 13: the front error against resolution, the escapes);
        # DAM_RES the a/dp values (default 40); DAM_FIXED_NU=1 also runs each at the artificial
        # viscosity of a/dp 20's default (alpha = 0.05 a/dp / 20), files ending in _fixednu;
        # DAM_LINEAR the dfsph_linear_solver values (default: the default), files ending in _<it>
        for res in ${DAM_RES:-40}; do
            for linear in ${DAM_LINEAR:-default}; do
                for nu in "" ${DAM_FIXED_NU:+fixednu}; do
                    lin=${DAM_LINEAR:+$linear}
                    f="$W/dam_gpu_$res${nu:+_$nu}${lin:+_$lin}"
                    av=$(awk -v r="$res" 'BEGIN { print 0.05 * r / 20 }')
                    timeout "${DAM_T:-200}" $B validate dam-break --backend gpu --resolution "$res" \
                        ${nu:+--set artificial_viscosity=$av} ${lin:+--set dfsph_linear_solver=$lin} \
                        --json > "$f.json" 2> "$f.err"
                    stamp "dam $res ${lin:+$lin }${nu:+alpha $av }rc=$?"; cat "$f.json" | tee -a "$L"; echo | tee -a "$L"
                done
            done
        done ;;
    developed)
        # issue 13's benchmark: ms per step, iterations, measured error and the real-time factor
        # of a developed dam break (timed from 0.3 s simulated), DFSPH at its default tolerance
        # (DEV_SOLVERS: the methods, default dfsph wcsph; DEV_LINEAR: DFSPH's linear solver)
        for solver in ${DEV_SOLVERS:-dfsph wcsph}; do
            f="$W/developed_gpu_$solver${DEV_LINEAR:+_$DEV_LINEAR}"
            timeout "${DEV_T:-150}" $B scale --backend gpu --sizes "${DEV_SIZES:-100000,1000000}" --solver $solver \
                --steps 30 --from 0.3 ${DEV_LINEAR:+--linear-solver $DEV_LINEAR} --json > "$f.jsonl" 2> "$f.err"
            stamp "developed $solver ${DEV_LINEAR:-} rc=$?"; tee -a "$L" < "$f.jsonl"
        done ;;
    *) stamp "unknown part $part (want stress, skip, pareto, node, ab, hydro, dam, developed)" ;;
    esac
    pack
done
stamp end
