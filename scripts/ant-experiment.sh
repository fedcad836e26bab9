#!/usr/bin/env bash
# The ant-maze experiment (the paper's Figure 4): every config in CONFIGS x SEEDS, STEPS steps
# each (default: each config's own, 3M), one run at a time (each uses `num_envs` = 2 simulators,
# one per core here), each evaluated over 100 episodes when it ends; then `hsg report` into
# REPORT (default docs/results/ant).
#
# Resumable: a run with a checkpoint continues from it (`hsg train --resume`), a finished one is
# only evaluated if it has no eval.json, an evaluated one is skipped. Last, each config's learned
# paths (REPORT/paths-CONFIG.png: 10 eval episodes of its first seed over the maze). So the experiment can be
# stopped (Ctrl-C: a checkpoint) and run again in a later session to go on where it was.
# Needs `make build run-antmaze` first (hsg, out/antmaze/amdp.json).
set -euo pipefail
hsg=${HSG:-${CARGO_TARGET_DIR:-$HOME/.cache/hsg/target}/release/hsg}
configs=${CONFIGS:-ant-fixed ant ant-reuse ant-ppo ant-ppo-shaped ant-fixed-paper ant-paper ant-ppo-paper}
seeds=${SEEDS:-0 1 2 3 4}
runs_dir=${RUNS:-runs/ant-experiment}
report=${REPORT:-docs/results/ant}
mkdir -p "$runs_dir"
runs=()
for seed in $seeds; do
  for cfg in $configs; do
    run=$runs_dir/$cfg-seed$seed
    runs+=("$run")
    if [ -f "$run/eval.json" ]; then
      continue
    elif [ -d "$run/checkpoint" ]; then
      echo "resuming $run" >&2
      "$hsg" train --resume "$run" -q >> "$run.log" 2>&1
    elif [ ! -f "$run/metrics.csv" ]; then
      echo "training $run" >&2
      set_steps=()
      [ -n "${STEPS:-}" ] && set_steps=(--set "steps=$STEPS")
      /usr/bin/time -f "wall %e s" "$hsg" train --config "configs/$cfg.toml" --set "seed=$seed" --set "run_dir=$run" \
        "${set_steps[@]}" --force -q >> "$run.log" 2>&1
    fi
    "$hsg" eval "$run" --episodes 100 -q >> "$run.log" 2>&1
  done
done
"$hsg" report "${runs[@]}" -o "$report"
# The paper's Figure 3 with learned paths: 10 eval episodes of each config's first seed, drawn
# over the maze with the subgoals.
for cfg in $configs; do
  run=$runs_dir/$cfg-seed${seeds%% *}
  [ -f "$run/metrics.csv" ] || continue
  "$hsg" eval "$run" --episodes 10 --trajectories "$run/paths" -o "$run/eval-paths.json" -q
  "$hsg" render --env antmaze "$run"/paths/*.csv --subgoals out/antmaze/subgoals.json -o "$report/paths-$cfg.png" -q
done
