#!/usr/bin/env bash
# Redraws every figure of results/ outside results/study/ (which
# results/reproduce.sh writes) with the present binary, by re-running the
# commands the results/*.md files give for them: the four runs, the designs,
# the spectra, the recorded-leader verifications and the SUMO ring; the
# sweeps are redrawn from their rows (`cavsim merge DIR --out DIR`, no run
# again). Every run is seeded, so the data files come out as before; only
# timings and provenance differ.
#
#   results/redraw.sh [DATA_DIR]
#
# DATA_DIR holds i80_pairs_a.csv and i80_pairs_b.csv (default: $CAVSIM_DATA,
# else ../shared/data/ngsim). About 3 minutes on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${1:-${CAVSIM_DATA:-../shared/data/ngsim}}
for f in i80_pairs_a.csv i80_pairs_b.csv; do
    if [ ! -f "$D/$f" ]; then
        echo "redraw.sh: $D/$f not found: give the folder of the NGSIM extracts as the first argument" >&2
        exit 1
    fi
done
cargo build --release --locked
C=$PWD/target/release/cavsim
SUMO=$(bash sumo/install.sh | tail -n 1)
P=("$D/i80_pairs_a.csv" "$D/i80_pairs_b.csv")
for s in sugiyama_ring ring_one_cav platoon_i80_noise platoon_i80_wide_noise; do
    "$C" run "scenarios/$s.toml" --out "results/$s"
    rm -f "results/$s/trajectories.csv"
done
for d in results/sweep_*_sweep results/study/sweep_*_sweep; do
    "$C" merge "$d" --out "$d"
done
"$C" design --inventory tests/data/inventory_small.json --out results/design/design.json \
    --plots results/design/plots
"$C" design --inventory results/inventory_i80.json --out results/design/i80/design.json \
    --plots results/design/i80/plots
"$C" design --inventory results/inventory_i80_stable.json --out results/design/i80_stable/design.json \
    --plots results/design/i80_stable/plots
"$C" spectra "${P[@]}" --out results/dynamics/spectra
"$C" spectra "${P[@]}" --segment 30 --bands 0.2-0.5,0.5-1.0 --out results/dynamics/spectra_30s
for s in verify_platoon_i80 verify_platoon_i80_gain; do
    "$C" verify platoon "scenarios/$s.toml" --pairs "${P[@]}" --draws 4 --out "results/verify/$s"
done
for b in 0.05-0.2 0.2-0.5 0.5-1; do
    "$C" verify platoon scenarios/verify_platoon_i80_gain.toml --pairs "${P[@]}" --draws 4 \
        --band "$b" --out "results/verify/verify_platoon_i80_gain_band_$b"
done
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for p in 0.01 0.2; do
    sed -e "s/^penetration = 0.0/penetration = $p/" -e "s/^name = .*/name = \"ring_i80_idm_p$p\"/" \
        -e 's#"\.\./results/#"'"$PWD"'/results/#g' scenarios/ring_i80_idm.toml > "$T/ring_i80_idm_p$p.toml"
    "$C" sumo couple "$T/ring_i80_idm_p$p.toml" --sumo "$SUMO" --sumo-compat \
        --out "results/verify/sumo_ring_i80_idm_p$p"
    # the trajectories and SUMO's FCD are not kept
    rm -f results/verify/sumo_ring_i80_idm_p"$p"/*.csv results/verify/sumo_ring_i80_idm_p"$p"/sumo/fcd.xml
done
echo "== redrawn; see git status"
