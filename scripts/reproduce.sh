#!/usr/bin/env bash
# `make reproduce`: every table and figure docs/results.md shows, regenerated from the shipped
# configs. The paper's three experiments and h-DQN's first task (EXPERIMENTS, default "room game
# maze chain"), each config x SEEDS: the runs' `hsg train` commands from `hsg sweep`, JOBS at a
# time, each run then evaluated over EVAL_EPISODES episodes (its final agent, and its best-eval snapshot where it kept
# one); then `hsg report` over each experiment's runs into REPORT/EXPERIMENT/ (tables, learning
# curves with a band over seeds and the demos' return dashed, the options' success, the subgoal
# map; the maze's learned paths too), and the per-config table of each report copied into
# RESULTS between its markers (<!-- reproduce:EXPERIMENT --> ... <!-- /reproduce:EXPERIMENT -->).
#
# Resumable: an evaluated run is skipped, a stopped one (its checkpoint/, Ctrl-C or a kill) is
# resumed with `hsg train --resume`, a finished one without eval.json is only evaluated, anything
# else is trained from the start. Stop it and run it again to go on. The same seeds give the
# same runs, so the same tables, byte for byte.
#
# Knobs (environment): EXPERIMENTS; ROOM_CONFIGS, GAME_CONFIGS, MAZE_CONFIGS, CHAIN_CONFIGS (each experiment's
# configs, configs/NAME.toml); SEEDS (0-4, as `hsg sweep --seeds`); STEPS (every run's budget
# instead of its config's; for a smoke test); SETS (more `--set KEY=VALUE` for every run,
# space-separated); JOBS (2); EVAL_EPISODES (100; the chain's 1,000); RUNS (runs/reproduce); REPORT (docs/results);
# RESULTS (docs/results.md; empty: left alone); HSG (the binary).
# The game runs only where hsg was built with `ale` (make build-ale), with the ROM (make rom) and
# out/ale-room/amdp.json (make ale-room-amdp); otherwise it is skipped with a line saying why.
# Needs `make build room-amdp run-antmaze chain-amdp` (out/room/, out/antmaze/, out/chain/amdp.json).
set -euo pipefail
hsg=${HSG:-${CARGO_TARGET_DIR:-$HOME/.cache/hsg/target}/release/hsg}
experiments=${EXPERIMENTS:-room game maze chain}
seeds=${SEEDS:-0-4}
jobs_at_once=${JOBS:-2}
runs_root=${RUNS:-runs/reproduce}
report_root=${REPORT:-docs/results}
results=${RESULTS-docs/results.md}
mkdir -p "$runs_root"

configs_of() {
  case $1 in
    room) echo "${ROOM_CONFIGS:-room-fixed room room-reuse room-dqn room-dqfd room-nodemos room-fixed-nodemos room-hdqn room-hdqn-pretrain}" ;;
    game) echo "${GAME_CONFIGS:-ale-room-fixed ale-room ale-room-dqn ale-room-dqfd}" ;;
    maze) echo "${MAZE_CONFIGS:-ant-fixed ant ant-reuse ant-ppo ant-ppo-shaped ant-fixed-paper ant-paper ant-ppo-paper}" ;;
    chain) echo "${CHAIN_CONFIGS:-chain-hdqn chain-dqn}" ;;
    *) echo "reproduce: no experiment \"$1\" (room, game, maze, chain)" >&2; exit 2 ;;
  esac
}

# Minutes per million environment steps, training and evaluation together, two runs at a time on
# the 2-core development machine (sessions 29-30): what the estimate below multiplies.
minutes_per_million() {
  case $1 in
    room) echo 1.0 ;;
    ale:*) echo 15 ;;
    antmaze) echo 7 ;;
    chain) echo 3 ;;
    *) echo 1.0 ;;
  esac
}

sets=()
[ -n "${STEPS:-}" ] && sets+=(--set "steps=$STEPS")
for s in ${SETS:-}; do sets+=(--set "$s"); done

# Why the game cannot run here, or nothing.
game_missing() {
  local probe
  probe=$(mktemp -d)
  if ! "$hsg" demos --env ale:montezuma_revenge --n 1 --seed 0 -o "$probe/demos" -q 2> "$probe/err"; then
    head -1 "$probe/err"
  elif [ ! -f out/ale-room/amdp.json ]; then
    echo "no out/ale-room/amdp.json (make ale-room-amdp)"
  fi
  rm -rf "$probe"
}

# The runs of experiment $1 as "RUN_DIR<TAB>TRAIN COMMAND" lines, from `hsg sweep`.
job_lines() {
  local exp=$1 files=()
  for c in $(configs_of "$exp"); do files+=("configs/$c.toml"); done
  mkdir -p "$runs_root/$exp"
  "$hsg" sweep --config "${files[@]}" --seeds "$seeds" "${sets[@]}" --runs "$runs_root/$exp" --hsg "$hsg" \
    -o "$runs_root/$exp/jobs.txt" -q
  awk '{ for (i = 1; i < NF; i++) if ($i ~ /^run_dir=/) d = substr($i, 9); print d "\t" $0 }' "$runs_root/$exp/jobs.txt"
}

# Eval episodes of experiment $1: the chain's 1,000 tell a success rate of 0.17 from 0.2 (its
# best); elsewhere 100 (99% from 100% in the room).
episodes_of() {
  if [ "$1" = chain ]; then echo "${EVAL_EPISODES:-1000}"; else echo "${EVAL_EPISODES:-100}"; fi
}

# One run: train, resume or nothing, then evaluate what is not evaluated yet; fails at the first
# step that fails (it runs where `set -e` does not reach: a job whose failure is reported).
run_one() {
  local run=$1 command=$2 episodes=$3
  if [ -f "$run/eval.json" ]; then
    return
  elif [ -d "$run/checkpoint" ]; then
    echo "resuming $run" >&2
    "$hsg" train --resume "$run" -q >> "$run.log" 2>&1 || return
  elif [ ! -f "$run/options/steps.json" ]; then   # written last by a run that finished
    echo "training $run" >&2
    eval "$command --force" >> "$run.log" 2>&1 || return   # a sweep line is a shell command
  fi
  if [ -d "$run/best-eval" ] && [ ! -f "$run/best-eval/eval.json" ]; then
    "$hsg" eval "$run" --episodes "$episodes" --best-eval -q >> "$run.log" 2>&1 || return
  fi
  "$hsg" eval "$run" --episodes "$episodes" -q >> "$run.log" 2>&1
}

# The steps a run of config $1 takes (its budget and h-DQN's pretraining), and its simulator.
steps_and_env() {
  "$hsg" train --config "configs/$1.toml" "${sets[@]}" --print-config 2> /dev/null |
    awk -F' = ' '/^env = / { gsub(/"/, "", $2); env = $2 } /^steps = / && !s { s = $2 } /^pretrain_steps = / { p = $2 }
                 END { print s + p, env }'
}

# Minutes $1 as a person reads them.
wall() {
  awk -v m="$1" 'BEGIN { if (m < 90) printf "%d min", m + 0.5; else printf "%.1f h", m / 60 }'
}

# Which experiments run, and the estimate of their wall time, before anything starts.
selected=()
total=0
for exp in $experiments; do
  configs_of "$exp" > /dev/null
  if [ "$exp" = game ]; then
    why=$(game_missing)
    if [ -n "$why" ]; then
      echo "reproduce: skipping the real game: $why" >&2
      continue
    fi
  fi
  selected+=("$exp")
  job_lines "$exp" > "$runs_root/$exp.jobs"   # a config that does not read stops everything here
  minutes=0 todo=0 done_runs=0
  for c in $(configs_of "$exp"); do
    read -r steps env < <(steps_and_env "$c")
    rate=$(minutes_per_million "$env")
    for run in $(cut -f1 "$runs_root/$exp.jobs" | grep "/$c-seed[0-9]*$"); do
      if [ -f "$run/eval.json" ]; then
        done_runs=$((done_runs + 1))
      else
        todo=$((todo + 1))
        minutes=$(awk -v m="$minutes" -v s="$steps" -v r="$rate" 'BEGIN { print m + s / 1e6 * r }')
      fi
    done
  done
  # The rates are of two runs sharing the machine's two cores: JOBS beyond 2 buys nothing there.
  minutes=$(awk -v m="$minutes" -v j="$jobs_at_once" 'BEGIN { print m / (j < 2 ? 1 : 2) }')
  echo "reproduce: $exp: $todo runs to go ($done_runs done), about $(wall "$minutes") at $jobs_at_once at a time" >&2
  total=$(awk -v t="$total" -v m="$minutes" 'BEGIN { print t + m }')
done
echo "reproduce: about $(wall "$total") in all (rates of the 2-core development machine; yours may differ 3x)" >&2

for exp in "${selected[@]}"; do
  while IFS=$'\t' read -r run command; do
    while [ "$(jobs -rp | wc -l)" -ge "$jobs_at_once" ]; do
      wait -n
    done
    { run_one "$run" "$command" "$(episodes_of "$exp")" || { echo "reproduce: $run failed (its log: $run.log)" >&2; exit 1; }; } &
  done < "$runs_root/$exp.jobs"
  while [ "$(jobs -rp | wc -l)" -gt 0 ]; do
    wait -n
  done
  report=$report_root/$exp
  mapfile -t runs < <(cut -f1 "$runs_root/$exp.jobs")
  "$hsg" report "${runs[@]}" -o "$report" -q
  if [ "$exp" = maze ]; then
    # The paper's Figure 3 with learned paths: 10 eval episodes of each config's first seed.
    for run in "${runs[@]}"; do
      case $run in *-seed"${seeds%%[-,]*}") ;; *) continue ;; esac
      name=$(basename "$run")
      "$hsg" eval "$run" --episodes 10 --trajectories "$run/paths" -o "$run/eval-paths.json" -q
      "$hsg" render --env antmaze "$run"/paths/*.csv --subgoals out/antmaze/subgoals.json \
        -o "$report/paths-${name%-seed*}.png" -q
    done
  fi
  if [ -n "$results" ] && grep -q "^<!-- reproduce:$exp -->$" "$results"; then
    # The report's per-config table replaces what stood between the experiment's markers.
    sed -n '/^| config |/,$p' "$report/table.md" > "$report/.config-table"
    awk -v start="<!-- reproduce:$exp -->" -v end="<!-- /reproduce:$exp -->" -v table="$report/.config-table" '
      $0 == start { print; print ""; while ((getline line < table) > 0) print line; print ""; skip = 1; next }
      $0 == end { skip = 0 }
      !skip { print }' "$results" > "$results.new"
    mv "$results.new" "$results"
    rm "$report/.config-table"
    echo "reproduce: $exp's table in $results" >&2
  fi
done
