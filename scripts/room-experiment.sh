#!/usr/bin/env bash
# The room experiment of issue 4: 5 seeds x 2M steps of each config in CONFIGS (default: the
# fixed meta-controller and the flat DQN baseline; configs/room.toml is Q-learning,
# configs/room-reuse.toml policy reuse), JOBS runs at a time (default 2), each evaluated
# (100 episodes at option epsilon 0.05, as trained, and with each option's best network) when it ends. Runs in runs/CONFIG-seedS/
# (input.toml, log.txt, metrics.csv, eval.json, eval-as-trained.json); then the README's table.
# Needs `make run` first (hsg with feature torch, out/room/amdp.json). TABLE_ONLY=1 prints the
# table of the runs already in runs/ without training.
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
    [ -n "${TABLE_ONLY:-}" ] || sed -e "s/^seed = .*/seed = $seed/" -e "s#^run_dir = .*#run_dir = \"$out\"#" -e "s/^steps = .*/steps = $steps/" \
      configs/$cfg.toml > "$out/input.toml"
    runs+=("$out")
  done
done
# TABLE_ONLY=1: only the table, from runs already there.
[ -n "${TABLE_ONLY:-}" ] || printf '%s\n' "${runs[@]}" | xargs -P "$jobs_at_once" -I{} sh -c \
  "$hsg train --config {}/input.toml -q > {}/log.txt 2>&1 && $hsg eval {} --episodes 100 -q >> {}/log.txt 2>&1 \
   && $hsg eval {} --episodes 100 --as-trained -o {}/eval-as-trained.json -q >> {}/log.txt 2>&1 \
   && $hsg eval {} --episodes 100 --best -o {}/eval-best.json -q >> {}/log.txt 2>&1"
printf '| run | first training episode with return 400 (step) | doors / keys in training | training return, best 250k window | training return, last 250k | eval return (eps 0.05) | eval return (as trained) | eval return, best networks (eps 0.05) |\n'
printf '|:--|--:|--:|--:|--:|--:|--:|--:|\n'
for out in "${runs[@]}"; do
  first=$(awk -F, 'NR > 1 && $3 >= 400 { print $1; exit }' "$out/metrics.csv")
  counts=$(awk -F, 'NR > 1 { if ($5 == 1) d++; if ($3 >= 100) k++ } END { printf "%d / %d", d, k }' "$out/metrics.csv")
  windows=$(awk -F, -v last=$(( (steps - 1) / 250000 )) 'NR > 1 { b = int(($1 - 1) / 250000); n[b]++; r[b] += $3 }
    END { best = 0; for (i in n) if (r[i] / n[i] > best) best = r[i] / n[i]; printf "%.1f | %.1f", best, r[last] / n[last] }' "$out/metrics.csv")
  mean() { python3 -c "import json; print(round(json.load(open('$1'))['mean_return'], 1))"; }
  echo "| $out | ${first:-never} | $counts | $windows | $(mean "$out/eval.json") | $(mean "$out/eval-as-trained.json") | $(mean "$out/eval-best.json") |"
done
