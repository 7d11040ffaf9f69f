#!/usr/bin/env bash
# Regenerates the figures in docs/figures from the shipped scenarios.
# tools/make-figures.sh   (from the repository root)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -p host-sim --release
sim=target/release/host-sim
out=$(mktemp -d)
for s in speed-steps position-square speed-steps-ideal position-square-ideal robust-rr \
         robust-rr-position startup dol speed-steps-paper-digital; do
    "$sim" run "$s" --out "$out/$s" > /dev/null
    cp "$out/$s/$s.png" "docs/figures/$s.png"
done
# The rotor adaptation: each scenario with it (the default) and without.
for s in robust-rr robust-rr-position thermal-drift cold-start; do
    "$sim" run "$s" --out "$out/$s-off" --set controller.rotor_adaptation.kind=off > /dev/null
    cp "$out/$s-off/$s.png" "docs/figures/$s-off.png"
done
for s in thermal-drift cold-start; do
    "$sim" run "$s" --out "$out/$s" > /dev/null
    cp "$out/$s/$s.png" "docs/figures/$s.png"
done
for s in robust-inertia robust-inertia-position; do
    "$sim" run "$s" --out "$out/$s" > /dev/null
    cp "$out/$s/$s.png" "docs/figures/$s.png"
done
"$sim" compare speed-steps --out "$out/compare" > /dev/null
cp "$out/compare/compare.png" docs/figures/compare-smc.png
cp "$out/compare/compare.csv" docs/figures/compare-smc.csv
"$sim" sweep crates/host-sim/sweeps/robust-rr-mc.toml --out "$out/mc" > /dev/null
cp "$out/mc/envelope.png" docs/figures/robust-rr-mc-envelope.png
"$sim" sweep crates/host-sim/sweeps/robust-rr-mc-off.toml --out "$out/mc-off" > /dev/null
cp "$out/mc-off/envelope.png" docs/figures/robust-rr-mc-off-envelope.png
rm -rf "$out"
ls -la docs/figures
