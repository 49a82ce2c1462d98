#!/usr/bin/env bash
# Recurrent DDPG / TD3 / SAC on InvertedPendulum-v5, vanilla and
# --crit, with the CPU-sized settings below (the defaults, N = 512 and 48-step windows of 64
# sequences at one update per step, are what a GPU user should run).
# Usage: bash benchmarks/learning/offpolicy.sh "td3 sac ddpg" "1 2 3" [total_timesteps] [parallel runs]
set -euo pipefail
cd "$(dirname "$0")/../.."
algos=${1:-td3 sac ddpg}; seeds=${2:-1 2 3}; steps=${3:-50000}; parallel=${4:-1}
CPU="--hidden-size 64 --critic-hidden-size 32 --seq-len 8 --burn-in 4 --batch-size 32 --q-hidden-size 64 --train-every 2"
export OMP_NUM_THREADS=1
jobs=()
for seed in $seeds; do
  for algo in $algos; do
    jobs+=("python algos/${algo}_crit.py --seed $seed --total-timesteps $steps $CPU")
    jobs+=("python algos/${algo}_crit.py --seed $seed --total-timesteps $steps $CPU --crit")
  done
done
mkdir -p benchmarks/logs
# log name: algo, seed, variant (the full command is the log's first line)
printf '%s\n' "${jobs[@]}" | xargs -P "$parallel" -I CMD bash -c \
  'log="benchmarks/logs/$(echo CMD | awk "{print \$2\"_s\"\$4}" | tr "/" "_")$(echo CMD | grep -qE -- "--crit( |\$)" && echo _crit).log"; echo CMD > "$log"; CMD >> "$log" 2>&1'
