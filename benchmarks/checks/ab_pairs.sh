#!/usr/bin/env bash
# Did a change move recurrent PPO's learning or its speed? Trains PPO at its defaults from git
# revision REV (checked out in a temporary worktree) beside this working tree's PPO, seed by
# seed, the two runs of a seed side by side (one thread each, so both see the same machine),
# then prints both series: steps to 900 (mean-20 of the training returns), final return, SPS.
#
#   bash benchmarks/checks/ab_pairs.sh REV [SEEDS, default "1 2 3 4 5"] [STEPS, default 150000] [FLAGS...]
#   bash benchmarks/checks/ab_pairs.sh HEAD~3 "1 2 3" 150000 --env-id InvertedPendulum-v5
set -euo pipefail
cd "$(dirname "$0")/../.."
rev=${1:?usage: $0 REV [SEEDS] [STEPS] [FLAGS...]}; seeds=${2:-1 2 3 4 5}; steps=${3:-150000}; shift $(($# < 3 ? $# : 3))
base_tree=$(mktemp -d)/base
git worktree add --detach --quiet "$base_tree" "$rev"
trap 'git worktree remove --force "$base_tree"; rmdir "$(dirname "$base_tree")"' EXIT
export OMP_NUM_THREADS=1
out=$PWD/runs/ab_$(date +%s); mkdir -p "$out/base" "$out/new"
train() {  # train TREE NAME SEED [FLAGS...]: one run under $out/NAME, with that tree's code
  local tree=$1 name=$2 seed=$3; shift 3
  (cd "$out/$name" && PYTHONPATH=$tree python "$tree/algos/ppo_crit.py" --threads 1 --seed "$seed" \
    --total-timesteps "$steps" --checkpoint-every 0 --exp-name "ppo_$name" "$@" > "seed$seed.log" 2>&1) ||
    echo "$name seed $seed failed: $out/$name/seed$seed.log" >&2
}
for s in $seeds; do
  train "$base_tree" base "$s" "$@" & train "$PWD" new "$s" "$@"; wait
done
echo "base: $(git rev-parse --short "$rev"); new: this working tree ($(git rev-parse --short HEAD)$(git diff --quiet HEAD || echo ', with changes'))"
python benchmarks/tables/summarize.py --pattern "$out/*/runs/*"
python benchmarks/tables/seed_intervals.py --pattern "$out/*/runs/*" --recorded "" --per-seed
