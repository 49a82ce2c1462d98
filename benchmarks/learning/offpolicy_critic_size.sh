#!/usr/bin/env bash
# Recurrent TD3 and SAC with 128-unit critic cores
# and 256-wide Q heads (the actor core stays N = 64, windows of 4 burn-in + 8 trained steps, 32
# windows per update), against offpolicy_cpu_sizes.sh's 32-unit critics and 64-wide heads. Two runs at a
# time, one thread each.
#   InvertedPendulum-v5, 50k steps, one update per env step: TD3 and SAC, the seeds given
#   (default "1 2"), and --crit for seed 1
#   cleancrit/HalfCheetah-P-v5, 200k steps, one update per 4 env steps: TD3, recurrent and --no-memory
# Usage: bash benchmarks/learning/offpolicy_critic_size.sh ["seeds"]
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${1:-1 2}
BIG="--hidden-size 64 --critic-hidden-size 128 --q-hidden-size 256 --seq-len 8 --burn-in 4 --batch-size 32"
export OMP_NUM_THREADS=1
jobs=()
for algo in td3 sac; do
  for seed in $seeds; do
    jobs+=("python algos/${algo}_crit.py --seed $seed --total-timesteps 50000 $BIG --exp-name ${algo}_bigcritic")
  done
  jobs+=("python algos/${algo}_crit.py --seed 1 --total-timesteps 50000 $BIG --crit --exp-name ${algo}_bigcritic_crit")
done
for m in "" "--no-memory"; do
  jobs+=("python algos/td3_crit.py --env-id cleancrit/HalfCheetah-P-v5 --seed 1 --total-timesteps 200000 $BIG --train-every 4 --exp-name td3_hcp_bigcritic${m:+_nomem} $m")
done
mkdir -p benchmarks/logs
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I CMD bash -c \
  'log="benchmarks/logs/bigcritic_$(echo CMD | md5sum | cut -c1-8).log"; echo CMD > "$log"; CMD >> "$log" 2>&1'
python benchmarks/tables/summarize.py --pattern "runs/*bigcritic*"
