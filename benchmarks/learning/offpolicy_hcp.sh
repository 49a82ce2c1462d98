#!/usr/bin/env bash
# Does the recurrence help on a masked task? Recurrent TD3 (or SAC) on
# cleancrit/HalfCheetah-P-v5 (positions only) against the same with --no-memory (state zeroed
# every step, no previous action), 200k steps, one update per 4 env steps, the CPU-sized settings
# of offpolicy_ip.sh, a deterministic evaluation of 10 episodes every 20,000 steps. Two runs side by side.
# Usage: bash benchmarks/learning/offpolicy_hcp.sh [algo, default td3] [seed, default 1] ["extra flags"] [exp-name suffix]
set -euo pipefail
cd "$(dirname "$0")/../.."
algo=${1:-td3}; seed=${2:-1}; extra_flags=${3:-}; suffix=${4:-}
CPU="--hidden-size 64 --critic-hidden-size 128 --q-hidden-size 256 --seq-len 8 --burn-in 4 --batch-size 32"
export OMP_NUM_THREADS=1
mkdir -p benchmarks/logs
for m in "" "--no-memory"; do
  name=${algo}_hcp${suffix}${m:+_nomem}
  python algos/${algo}_crit.py --env-id cleancrit/HalfCheetah-P-v5 --seed $seed --total-timesteps 200000 $CPU \
    --train-every 4 --eval-every 20000 $extra_flags --exp-name $name $m > benchmarks/logs/${name}_s${seed}.log 2>&1 &
done
wait
python benchmarks/tables/summarize.py --pattern "runs/cleancrit-HalfCheetah-P-v5__${algo}_hcp${suffix}*__${seed}__*" --threshold 1000
