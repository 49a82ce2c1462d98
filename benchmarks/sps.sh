#!/usr/bin/env bash
# Issue 2, criteria 4 and 5: steps per second of vanilla and --crit PPO at N = 512, default
# settings, one thread, same run length, one after the other on an otherwise idle machine.
# Usage: bash benchmarks/sps.sh [total_timesteps]
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-61440}
export OMP_NUM_THREADS=1
for variant in "" "--crit"; do
  python algos/ppo_crit.py --total-timesteps "$steps" --threads 1 --no-save-model \
    --exp-name "sps${variant:+_crit}" $variant | tail -n 1
done
python benchmarks/summarize.py --pattern "runs/*__sps*" --threshold 900
