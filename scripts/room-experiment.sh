#!/usr/bin/env bash
# The room experiment of issue 4: 5 seeds x 2M steps, hierarchical (configs/room.toml) and flat
# DQN (configs/room-dqn.toml), JOBS runs at a time (default 2); runs in runs/room-seedS, runs/room-dqn-seedS.
# Needs `make build-torch` and out/room/amdp.json (`make run` then `hsg build`).
set -euo pipefail
hsg=${HSG:-${CARGO_TARGET_DIR:-target}/release/hsg}
steps=${STEPS:-2000000}
jobs_at_once=${JOBS:-2}
jobs=()
for seed in 0 1 2 3 4; do
  for cfg in room room-dqn; do
    out=runs/$cfg-seed$seed
    mkdir -p "$out"
    sed -e "s/^seed = .*/seed = $seed/" -e "s#^run_dir = .*#run_dir = \"$out\"#" -e "s/^steps = .*/steps = $steps/" \
      configs/$cfg.toml > "$out/input.toml"
    jobs+=("$out")
  done
done
printf '%s\n' "${jobs[@]}" | xargs -P "$jobs_at_once" -I{} sh -c "$hsg train --config {}/input.toml -q > {}/log.txt 2>&1"
echo "runs in runs/*-seed*: metrics.csv per run"
