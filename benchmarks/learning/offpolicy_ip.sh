#!/usr/bin/env bash
# Recurrent TD3 / SAC / DDPG on InvertedPendulum-v5 (the critics' tanh cores at their init's
# diagonal), 50k steps, one update per env step (DDPG: per 2), a deterministic evaluation of 10 episodes every 5,000 steps.
# CPU-sized: N = 64 actor core, 128-unit critic cores, 256-wide Q heads (the default width),
# windows of 4 burn-in + 8 trained steps, 32 windows per update. Two runs at a time, one thread each.
# Usage: bash benchmarks/learning/offpolicy_ip.sh ["td3 sac ddpg"] ["1 2 3"] ["vanilla crit"] ["extra flags"] [exp-name suffix]
#   e.g. bash benchmarks/learning/offpolicy_ip.sh td3 3 vanilla "--actor-state recompute" _recompute
set -euo pipefail
cd "$(dirname "$0")/../.."
algos=${1:-td3 sac ddpg}; seeds=${2:-1 2 3}; variants=${3:-vanilla crit}; extra_flags=${4:-}; suffix=${5:-}
CPU="--hidden-size 64 --critic-hidden-size 128 --q-hidden-size 256 --seq-len 8 --burn-in 4 --batch-size 32"
export OMP_NUM_THREADS=1
jobs=()
for seed in $seeds; do
  for algo in $algos; do
    extra=""; [ "$algo" = ddpg ] && extra="--train-every 2"
    for v in $variants; do
      flag=""; [ "$v" = crit ] && flag="--crit"
      jobs+=("python algos/${algo}_crit.py --seed $seed --total-timesteps 50000 $CPU $extra $flag $extra_flags --exp-name ${algo}_ip_${v}${suffix}")
    done
  done
done
mkdir -p benchmarks/logs
printf '%s\n' "${jobs[@]}" | xargs -P 2 -I CMD bash -c \
  'log="benchmarks/logs/offpolicy_ip_$(echo CMD | md5sum | cut -c1-8).log"; echo CMD > "$log"; CMD >> "$log" 2>&1'
python benchmarks/tables/summarize.py --pattern "runs/InvertedPendulum-v5__*_ip_*"
