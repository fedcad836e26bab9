#!/usr/bin/env bash
# The bytes a binary's runs write, as one file of checksums: every shipped config (or CONFIGS)
# trained for its first STEPS steps (200k) at seed 0, then evaluated over 5 episodes; the
# sha256 of metrics.csv, options.csv, meta.json, every weights file and eval.json of each run.
# A refactor proves itself with two of them (the binary before and after) that `diff` finds
# equal:
#   scripts/fingerprint.sh OLD_HSG logs/fp-old; scripts/fingerprint.sh NEW_HSG logs/fp-new
#   diff logs/fp-old/fingerprint.txt logs/fp-new/fingerprint.txt
# h-DQN with pretraining runs 100k pretraining steps then 100k (its 2.5M would be the whole
# budget). Configs of the real game (ale-*) run only with ALE=1 (a binary built with `ale`, the
# ROM in HSG_ROM, and out/ale-room/ from `make ale-room-amdp`); otherwise they are skipped with
# a line saying so. Needs `make run` (the room's and the maze's amdp.json).
set -euo pipefail
hsg=${1:?usage: fingerprint.sh HSG OUT_DIR}
out=${2:?usage: fingerprint.sh HSG OUT_DIR}
steps=${STEPS:-200000}
jobs=${JOBS:-2}
configs=${CONFIGS:-$(cd configs && ls *.toml | sed 's/\.toml$//')}
mkdir -p "$out"
list=()
for c in $configs; do
  if [[ $c == ale-* && ${ALE:-0} != 1 ]]; then
    echo "skipped $c (the real game: ALE=1 runs it)" >&2
    continue
  fi
  list+=("$c")
done
one() {
  local hsg=$1 out=$2 steps=$3 c=$4
  local sets=(--set "steps=$steps" --set "seed=0" --set "run_dir=\"$out/$c\"" --set "checkpoint_every=0")
  [[ $c == room-hdqn-pretrain ]] && sets=(--set "steps=$((steps / 2))" --set "hdqn.pretrain_steps=$((steps / 2))" "${sets[@]:2}")
  "$hsg" train --config "configs/$c.toml" "${sets[@]}" --force -q
  "$hsg" eval "$out/$c" --episodes 5 -q
}
export -f one
printf '%s\n' "${list[@]}" | xargs -P "$jobs" -I{} bash -c 'one "$@"' _ "$hsg" "$out" "$steps" {}
(cd "$out" && find "${list[@]}" -type f \( -name '*.csv' -o -name '*.json' -o -name '*.safetensors' \) | sort | xargs sha256sum) \
  > "$out/fingerprint.txt"
echo "$(wc -l < "$out/fingerprint.txt") files of ${#list[@]} runs -> $out/fingerprint.txt"
