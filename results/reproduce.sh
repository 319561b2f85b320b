#!/usr/bin/env bash
# Reproduces every table and figure of results/study.md from the NGSIM
# extracts, into results/study/ (or OUT): data, calibration, dynamics, design,
# verification on recorded leaders and on the long ring, and SUMO.
#
#   results/reproduce.sh [--full] [DATA_DIR] [OUT]
#
# DATA_DIR holds i80_pairs_a.csv, i80_pairs_b.csv and
# us101_0750-0805_raw_head.csv (default: $CAVSIM_DATA, else ../shared/data/ngsim).
# SUMO comes from sumo/install.sh (run here when missing). Every run is seeded
# (seed 1 unless stated), so a second run writes the same figures; only the
# timings differ. About 4 minutes on two cores (the timings are in
# OUT/logs/timings.txt). The fits that match the data's band gains take 8
# minutes more to calibrate (`--objective mix+gain` replays every candidate):
# by default their inventory is copied from results/dynamics/, which the
# same command wrote; `--full` calibrates them again (17 minutes in all; the
# 172 entries came out identical when this script was written).
set -euo pipefail
cd "$(dirname "$0")/.."
FULL=0
if [ "${1:-}" = "--full" ]; then
    FULL=1
    shift
fi
D=${1:-${CAVSIM_DATA:-../shared/data/ngsim}}
OUT=${2:-results/study}
for f in i80_pairs_a.csv i80_pairs_b.csv us101_0750-0805_raw_head.csv; do
    if [ ! -f "$D/$f" ]; then
        echo "reproduce.sh: $D/$f not found: give the folder of the NGSIM extracts as the first argument" >&2
        exit 1
    fi
done
cargo build --release --locked
C=$PWD/target/release/cavsim
SUMO=$(bash sumo/install.sh | tail -n 1)
mkdir -p "$OUT/logs"
OUT=$(cd "$OUT" && pwd)
D=$(cd "$D" && pwd)
P=("$D/i80_pairs_a.csv" "$D/i80_pairs_b.csv")
: > "$OUT/logs/timings.txt"
T0=$SECONDS
T=$SECONDS
# run NAME CMD...: the command's output to the screen and OUT/logs/NAME.txt
run() {
    local name=$1
    shift
    echo "== $name"
    "$@" 2>&1 | tee "$OUT/logs/$name.txt"
    echo "$name $((SECONDS - T)) s" >> "$OUT/logs/timings.txt"
    T=$SECONDS
}
# scenario NAME SRC [SED...]: a copy of scenarios/SRC in OUT/scenarios/ reading
# this study's inventories and designs (OUT mirrors the layout of results/,
# and a scenario's paths are relative to its file)
scenario() {
    local name=$1 src=$2
    shift 2
    mkdir -p "$OUT/scenarios"
    sed 's#"\.\./results/#"../#g' "scenarios/$src" | sed "$@" > "$OUT/scenarios/$name.toml"
}
BOX=(--threads 2 --seed 1 --min-frames 600)
WIDE=(--bound alpha=0.05,10 --bound beta=0,10)
HEARD='source = "ahead", count = 10, range = 200, delay = 0.5, filter = 2'
RATES=0,0.01,0.02,0.03,0.05,0.07,0.1,0.15,0.2,0.3,0.5

# 1. Data: raw against smoothed speeds and accelerations (the paper's Fig. 3/6)
mkdir -p "$OUT/tmp"
run smooth "$C" smooth "$D/us101_0750-0805_raw_head.csv" --out "$OUT/tmp/us101_smoothed.csv" --plots "$OUT/data"
rm -rf "$OUT/tmp"

# 2. Calibration: the paper's GA and bounds (its GA trace and a headway fit,
# Fig. 7, on calibrate's default pair: the first whose fit is within its delay
# margin, stable at the step and damps long waves), and DE with wide bounds
# matching the data's band gains
run calibrate_paper "$C" calibrate "${P[@]}" "${BOX[@]}" --paper --out "$OUT/inventory_i80.json" \
    --plots "$OUT/calibration"
mkdir -p "$OUT/dynamics"
if [ "$FULL" = 1 ]; then
    run calibrate_gain "$C" calibrate "${P[@]}" "${BOX[@]}" "${WIDE[@]}" --objective mix+gain \
        --out "$OUT/dynamics/inventory_fvdm_wide_de_gain.json"
else
    echo "== calibrate_gain: copied from results/dynamics/ (--full calibrates it again)"
    cp results/dynamics/inventory_fvdm_wide_de_gain.json "$OUT/dynamics/"
fi

# 3. Dynamics: the data's band gains, and each inventory's drivers replayed
# behind their own leaders
run spectra "$C" spectra "${P[@]}" --out "$OUT/dynamics/spectra"
run spectra_paper "$C" spectra "${P[@]}" --inventory "$OUT/inventory_i80.json" --out "$OUT/dynamics/paper_bounds"
run spectra_gain "$C" spectra "${P[@]}" --inventory "$OUT/dynamics/inventory_fvdm_wide_de_gain.json" \
    --out "$OUT/dynamics/gain_matched"

# 4. Design (Fig. 8): the paper's objective on the string-unstable test
# inventory and on the I-80 fits; the variance objective (v* heard, each
# driver's noise) on both inventories; a variant that keeps a gap term
H="$OUT/design/heard"
mkdir -p "$H"
run design_paper_test "$C" design --inventory tests/data/inventory_small.json \
    --out "$OUT/design/paper_test.json" --plots "$OUT/design/paper_test"
run design_paper_i80 "$C" design --inventory "$OUT/inventory_i80.json" \
    --out "$OUT/design/paper_i80.json" --plots "$OUT/design/paper_i80"
run design_heard_i80 "$C" design --inventory "$OUT/inventory_i80.json" --objective heard --v-star "$HEARD" \
    --out "$H/i80_ahead.json"
run design_gain_variance "$C" design --inventory "$OUT/dynamics/inventory_fvdm_wide_de_gain.json" \
    --objective variance --draws 20 --out "$H/gain_variance_d20.json" --plots "$H/gain_variance_d20"
run design_i80_variance "$C" design --inventory "$OUT/inventory_i80.json" --objective variance --draws 20 \
    --out "$H/i80_variance_d20.json" --plots "$H/i80_variance_d20"
run design_i80_variance_box16 "$C" design --inventory "$OUT/inventory_i80.json" --objective variance --draws 20 \
    --k-max 2,16,16 --out "$H/i80_variance_d20_box16.json"
run design_i80_variance_gap "$C" design --inventory "$OUT/inventory_i80.json" --objective variance --draws 20 \
    --k-min 0.05,0,0 --lambda2 1.0 --out "$H/i80_variance_d20_gap.json"

# the study shows what each objective maximises (n_min for the paper's, the
# score for the variance objective); the other heatmaps are left out
rm -f "$OUT"/design/*/heatmap_n_s*.svg "$OUT"/design/*/heatmap_score_*.svg
rm -f "$H"/*/heatmap_n_*.svg

# 5. Verification on recorded leaders: 172 I-80 leaders, platoons of 10
# calibrated drivers with and without the designed CAV behind the head
mkdir -p "$OUT/verify"
scenario verify_platoon_i80 verify_platoon_i80.toml -e ''
scenario verify_platoon_i80_gain verify_platoon_i80_gain.toml -e ''
for s in verify_platoon_i80 verify_platoon_i80_gain; do
    run "$s" "$C" verify platoon "$OUT/scenarios/$s.toml" --pairs "${P[@]}" --draws 4 --out "$OUT/verify/$s"
done

# 6. The long ring of 100 I-80 fits (safety rule, noise): penetration sweeps
# with the k1 = 0 design and with the gap-keeping one; critical shares
scenario sweep_ring_i80 sweep_ring_i80.toml -e ''
scenario sweep_ring_i80_designed sweep_ring_i80.toml \
    -e 's#gains = { k1 = 0.0, k2 = 0.5, k3 = 0.1 }#design = "../design/heard/i80_variance_d20.json"#' \
    -e 's/^name = .*/name = "sweep_ring_i80_designed"/'
scenario sweep_ring_i80_gap_design sweep_ring_i80_gap_design.toml -e ''
for s in sweep_ring_i80 sweep_ring_i80_designed sweep_ring_i80_gap_design; do
    rm -rf "$OUT/$s"_sweep
    run "sweep_$s" "$C" sweep "$OUT/scenarios/$s.toml" --penetration $RATES --seeds 20 --out "$OUT/${s}_sweep"
done
run verify_ring_designed "$C" verify ring "$OUT/sweep_ring_i80_designed_sweep" --design "$H/i80_variance_d20.json" \
    --json "$OUT/verify/ring_i80_designed.json"
run verify_ring_gap "$C" verify ring "$OUT/sweep_ring_i80_gap_design_sweep" --design "$H/i80_variance_d20_gap.json" \
    --json "$OUT/verify/ring_i80_gap_design.json"
run verify_ring_gap_1.5 "$C" verify ring "$OUT/sweep_ring_i80_gap_design_sweep" --design "$H/i80_variance_d20_gap.json" \
    --threshold 1.5

# 7. SUMO: the ring of IDM fits (tau 0, Euler) that SUMO drives itself, with
# the designed CAVs coupled over TraCI at 20 %
run calibrate_idm "$C" calibrate "${P[@]}" "${BOX[@]}" --model idm --tau 0 --update euler \
    --out "$OUT/inventory_i80_idm.json"
run design_idm "$C" design --inventory "$OUT/inventory_i80_idm.json" --objective heard --v-star "$HEARD" \
    --speed 5.6 --draws 20 --out "$H/i80_idm_heard_d20.json"
scenario ring_i80_idm ring_i80_idm.toml -e ''
rm -rf "$OUT/sweep_ring_i80_idm_sweep"
run sweep_ring_i80_idm "$C" sweep "$OUT/scenarios/ring_i80_idm.toml" --penetration 0,0.01,0.02,0.05,0.1,0.2,0.3 \
    --seeds 10 --out "$OUT/sweep_ring_i80_idm_sweep"
scenario ring_i80_idm_p0.2 ring_i80_idm.toml -e 's/^penetration = 0.0/penetration = 0.2/' \
    -e 's/^name = .*/name = "ring_i80_idm_p0.2"/'
run sumo_couple "$C" sumo couple "$OUT/scenarios/ring_i80_idm_p0.2.toml" --sumo "$SUMO" --sumo-compat \
    --out "$OUT/verify/sumo_ring_i80_idm_p0.2"
# the trajectories and SUMO's FCD (400 MB) are not kept
rm -f "$OUT"/verify/sumo_ring_i80_idm_p0.2/*.csv "$OUT"/verify/sumo_ring_i80_idm_p0.2/sumo/fcd.xml

echo "total $((SECONDS - T0)) s" >> "$OUT/logs/timings.txt"
echo "== done in $((SECONDS - T0)) s: $OUT (timings: $OUT/logs/timings.txt)"
