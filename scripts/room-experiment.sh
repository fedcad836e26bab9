#!/usr/bin/env bash
# The room experiment of issue 4: 5 seeds x 2M steps of each config in CONFIGS (default: the
# fixed meta-controller and the flat DQN baseline; configs/room.toml is Q-learning,
# configs/room-reuse.toml policy reuse), JOBS runs at a time (default 2), each evaluated
# (100 episodes, option epsilon 0.05) when it ends. Runs in runs/CONFIG-seedS/ (input.toml,
# log.txt, metrics.csv, eval.json); then a table per run: steps to the first training episode
# with return >= 400, doors and keys in training, eval mean return.
# Needs `make run` first (hsg with feature torch, out/room/amdp.json).
set -euo pipefail
hsg=${HSG:-${CARGO_TARGET_DIR:-$HOME/.cache/hsg/target}/release/hsg}
steps=${STEPS:-2000000}
jobs_at_once=${JOBS:-2}
configs=${CONFIGS:-room-fixed room-dqn}
seeds=${SEEDS:-0 1 2 3 4}
runs=()
for seed in $seeds; do
  for cfg in $configs; do
    out=runs/$cfg-seed$seed
    mkdir -p "$out"
    sed -e "s/^seed = .*/seed = $seed/" -e "s#^run_dir = .*#run_dir = \"$out\"#" -e "s/^steps = .*/steps = $steps/" \
      configs/$cfg.toml > "$out/input.toml"
    runs+=("$out")
  done
done
printf '%s\n' "${runs[@]}" | xargs -P "$jobs_at_once" -I{} sh -c \
  "$hsg train --config {}/input.toml -q > {}/log.txt 2>&1 && $hsg eval {} --episodes 100 -q >> {}/log.txt 2>&1"
printf '| run | first return >= 400 (step) | doors / keys in training | eval mean return |\n|:--|--:|--:|--:|\n'
for out in "${runs[@]}"; do
  first=$(awk -F, 'NR > 1 && $3 >= 400 { print $1; exit }' "$out/metrics.csv")
  counts=$(awk -F, 'NR > 1 { if ($5 == 1) d++; if ($3 >= 100) k++ } END { printf "%d / %d", d, k }' "$out/metrics.csv")
  mean=$(python3 -c "import json; print(round(json.load(open('$out/eval.json'))['mean_return'], 1))")
  echo "| $out | ${first:-never} | $counts | $mean |"
done
