#!/usr/bin/env bash
# The room experiment (the paper's Figure 2): every config in CONFIGS x SEEDS, each config's own
# budget (or STEPS), JOBS runs at a time, through `hsg sweep` (one `hsg train` per line; the same
# list runs under GNU parallel or, with --emit slurm, on a cluster), each run then evaluated over
# 100 episodes (option epsilon 0.05), then `hsg report` into REPORT (tables, learning curves, the
# options' success, the subgoal map). `make reproduce` runs it. Needs `make build room-amdp`.
# A rerun replaces its runs (--force).
set -euo pipefail
hsg=${HSG:-${CARGO_TARGET_DIR:-$HOME/.cache/hsg/target}/release/hsg}
configs=${CONFIGS:-room-fixed room room-reuse room-dqn room-dqfd room-nodemos room-fixed-nodemos room-hdqn room-hdqn-pretrain}
seeds=${SEEDS:-0-4}
jobs=${JOBS:-2}
runs=${RUNS:-runs/room-experiment}
report=${REPORT:-docs/results}
mkdir -p "$runs"
set_steps=()
[ -n "${STEPS:-}" ] && set_steps=(--set "steps=$STEPS")
config_files=()
for c in $configs; do
  config_files+=("configs/$c.toml")
done
"$hsg" sweep --config "${config_files[@]}" --seeds "$seeds" "${set_steps[@]}" --runs "$runs" --hsg "$hsg" -o "$runs/jobs.txt"
# Each job: train (--force), then eval.
sed -e 's/ -q$/ --force -q/' "$runs/jobs.txt" \
  | awk -v hsg="$hsg" '{ for (i = 1; i < NF; i++) if ($i ~ /^run_dir=/) d = substr($i, 9); print $0 " && " hsg " eval " d " --episodes 100 -q" }' \
  | xargs -P "$jobs" -I{} sh -c '{}'
runs_done=()
for c in $configs; do
  runs_done+=("$runs/$c-seed"*)
done
"$hsg" report "${runs_done[@]}" -o "$report"
