#!/usr/bin/env bash
# VPG, DDPG, TD3 and SAC at CPU sizes on InvertedPendulum-v5 and HalfCheetah-P, in one queue, two runs at a time, one thread each.
# CPU-sized off-policy settings (see README): N = 64 actor core, 32-unit tanh critic cores,
# 64-wide Q heads, windows of 4 burn-in + 8 trained steps, 32 windows per update. The update
# ratio is the default (one update per env step) on InvertedPendulum, 1/2 for DDPG and 1/4 on
# HalfCheetah-P (SAC, then TD3). VPG runs at its defaults (N = 512).
# Usage: bash benchmarks/learning/offpolicy_cpu_sizes.sh [seeds for VPG/TD3/SAC, default "1 2 3"]
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${1:-1 2 3}
CPU="--hidden-size 64 --critic-hidden-size 32 --q-hidden-size 64 --seq-len 8 --burn-in 4 --batch-size 32"
export OMP_NUM_THREADS=1
jobs=()
for seed in $seeds; do
  for algo in td3 sac; do
    for v in "" "--crit"; do jobs+=("python algos/${algo}_crit.py --seed $seed --total-timesteps 50000 $CPU $v"); done
  done
  for v in "" "--crit"; do jobs+=("python algos/vpg_crit.py --seed $seed --total-timesteps 200000 $v"); done
  if [ "$seed" = 1 ]; then
    for v in "" "--crit"; do jobs+=("python algos/ddpg_crit.py --seed 1 --total-timesteps 50000 $CPU --train-every 2 $v"); done
    for m in "" "--no-memory"; do
      jobs+=("python algos/sac_crit.py --env-id cleancrit/HalfCheetah-P-v5 --seed 1 --total-timesteps 200000 $CPU --train-every 4 --exp-name sac_hcp${m:+_nomem} $m")
    done
    for m in "" "--no-memory"; do
      jobs+=("python algos/td3_crit.py --env-id cleancrit/HalfCheetah-P-v5 --seed 1 --total-timesteps 200000 $CPU --train-every 4 --exp-name td3_hcp${m:+_nomem} $m")
    done
  fi
done
mkdir -p benchmarks/logs
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I CMD bash -c \
  'log="benchmarks/logs/issue4_$(echo CMD | md5sum | cut -c1-8).log"; echo CMD > "$log"; CMD >> "$log" 2>&1'
