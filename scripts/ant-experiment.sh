#!/usr/bin/env bash
# The ant-maze experiment (the paper's Figure 4): every config in CONFIGS x SEEDS, STEPS steps
# each (default: each config's own, 5M), JOBS runs at a time (default 2: each run steps one
# simulator, `num_envs` = 1, on one core), each evaluated over 100 episodes when it ends; then
# `hsg report` into REPORT (default docs/results/ant). A 5M-step run takes about 30 minutes on
# the 2-core development machine, two at a time.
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
jobs_at_once=${JOBS:-2}

# One run: train (or resume) it, then evaluate it.
run_one() {
  local cfg=$1 seed=$2 run=$3
  if [ -f "$run/eval.json" ]; then
    return
  elif [ -d "$run/checkpoint" ]; then
    echo "resuming $run" >&2
    "$hsg" train --resume "$run" -q >> "$run.log" 2>&1
  elif [ ! -f "$run/metrics.csv" ]; then
    echo "training $run" >&2
    local set_steps=()
    [ -n "${STEPS:-}" ] && set_steps=(--set "steps=$STEPS")
    /usr/bin/time -f "wall %e s" "$hsg" train --config "configs/$cfg.toml" --set "seed=$seed" --set "run_dir=$run" \
      "${set_steps[@]}" --force -q >> "$run.log" 2>&1
  fi
  "$hsg" eval "$run" --episodes 100 -q >> "$run.log" 2>&1
}

runs=()
for seed in $seeds; do
  for cfg in $configs; do
    run=$runs_dir/$cfg-seed$seed
    runs+=("$run")
    while [ "$(jobs -rp | wc -l)" -ge "$jobs_at_once" ]; do
      wait -n
    done
    run_one "$cfg" "$seed" "$run" &
  done
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do
  wait -n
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
