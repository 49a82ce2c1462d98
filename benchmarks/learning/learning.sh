#!/usr/bin/env bash
# PPO on InvertedPendulum-v5 with default settings, vanilla and
# --crit, seeds 1-3, 300k steps; two runs at a time, one thread each (a 2-core machine).
# Usage: bash benchmarks/learning/learning.sh [total_timesteps] [seeds...]
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-300000}; shift || true
seeds=${*:-1 2 3}
export OMP_NUM_THREADS=1
jobs=()
for seed in $seeds; do
  jobs+=("python algos/ppo_crit.py --seed $seed --total-timesteps $steps")
  jobs+=("python algos/ppo_crit.py --seed $seed --total-timesteps $steps --crit")
done
mkdir -p benchmarks/logs
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I CMD bash -c 'CMD > "benchmarks/logs/$(echo CMD | tr " /" "__").log" 2>&1'
python benchmarks/tables/summarize.py --pattern "runs/InvertedPendulum-v5__ppo_*" --threshold 900
