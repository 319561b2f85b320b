#!/bin/bash
# cavsim against SUMO on the same IDM ring, whole processes side by side:
# scenarios/idm_ring.toml (SUMO's IDM, 3,000 steps of 0.1 s) scaled to N
# vehicles at the same density, run by `cavsim run` (trajectories and plots
# off, every measure on) and by SUMO on the files `cavsim sumo export`
# writes (no outputs). Each run is timed from its start to its exit by a
# timer pinned to the last core, which its child inherits, so no `taskset`
# or `date` process falls inside the interval; the median of REPEATS runs is
# printed, and the table goes to OUT (default results/vs_sumo.md). cavsim's
# summary goes to a folder in memory (/dev/shm) where there is one: SUMO
# writes no file, and a disk's sync (about 1 ms here) is not the simulator's.
#   benches/vs_sumo.sh [SIZES] [REPEATS] [OUT]
# e.g. benches/vs_sumo.sh "22 200 2000 20000" 3
set -euo pipefail
cd "$(dirname "$0")/.."
sizes=${1:-"22 200 2000 20000"}
repeats=${2:-3}
out=${3:-results/vs_sumo.md}
cargo build --release --quiet
cavsim=target/release/cavsim
# SUMO's own binary, not sumo/.venv/bin/sumo, whose Python start-up would
# count against SUMO
sumo=${SUMO_BINARY:-$(ls sumo/.venv/lib/python3*/site-packages/sumo/bin/sumo 2>/dev/null | head -1)}
[ -x "$sumo" ] || sumo=$(command -v sumo) || { echo "no sumo: run sumo/install.sh" >&2; exit 1; }
export SUMO_HOME=${SUMO_HOME:-$(dirname "$(dirname "$sumo")")}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# memory for cavsim's outputs, else the work folder
runs=$work
if [ -d /dev/shm ] && [ -w /dev/shm ]; then
    runs=$(mktemp -d /dev/shm/vs_sumo.XXXXXX)
    trap 'rm -rf "$work" "$runs"' EXIT
fi

# median wall time (s) of running "$@" $repeats times, each a whole process
median() {
    python3 - "$repeats" "$work/err" "$@" <<'EOF'
import os, subprocess, sys, time
os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
repeats, err, cmd = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
times = []
for _ in range(repeats):
    with open(err, "w") as e:
        t0 = time.perf_counter()
        code = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=e).returncode
        times.append(time.perf_counter() - t0)
    if code != 0:
        sys.stderr.write(open(err).read())
        sys.exit(1)
times.sort()
print(f"{times[(repeats - 1) // 2]:.5f}")
EOF
}

{
    echo "| vehicles | cavsim run (s) | SUMO $("$sumo" --version | head -1 | awk '{print $NF}') (s) | SUMO / cavsim |"
    echo "|---:|---:|---:|---:|"
} >"$work/table"
for n in $sizes; do
    sc="$work/ring_$n.toml"
    length=$(python3 -c "print(round(230.0 * $n / 22, 6))")
    sed -e "s/^count = 22$/count = $n/" -e "s/^length = 230.0$/length = $length/" \
        -e 's/^name = "idm_ring"/name = "idm_ring_'"$n"'"/' scenarios/idm_ring.toml >"$sc"
    printf 'trajectories = false\nplots = false\n' >>"$sc"
    "$cavsim" sumo export "$sc" --out "$work/sumo_$n" >/dev/null
    cfg=$(ls "$work/sumo_$n"/*.sumocfg)
    c=$(median "$cavsim" run "$sc" --out "$runs/run_$n")
    s=$(median "$sumo" -c "$cfg" --no-warnings true --duration-log.statistics false)
    ratio=$(python3 -c "print(f'{$s / $c:.0f}x')")
    echo "| $n | $c | $s | $ratio |" | tee -a "$work/table"
done
{
    echo "Measured by \`benches/vs_sumo.sh \"$sizes\" $repeats\` on $(date -u +%Y-%m-%d), $(nproc) cores,"
    echo "load average $(cut -d' ' -f1-3 /proc/loadavg) before the last run; medians of $repeats whole processes,"
    echo "each pinned to one core by its timer; cavsim's summary written to $([ "$runs" = "$work" ] && echo "the disk" || echo "/dev/shm")."
    echo
    cat "$work/table"
} >"$out"
echo "wrote $out"
