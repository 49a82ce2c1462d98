#!/usr/bin/env bash
# Issue 2, criteria 4 and 5: steps per second of PPO at N = 512, default settings, one thread,
# same run length, one run after the other on an otherwise idle machine:
#   vanilla; --crit with both lambdas 0 (pays the full regularizer cost but learns exactly like
#   vanilla, so both see the same episodes: the clean cost ratio); --crit with its defaults.
# Usage: bash benchmarks/sps.sh [total_timesteps]
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-61440}
export OMP_NUM_THREADS=1
run() { python algos/ppo_crit.py --total-timesteps "$steps" --threads 1 --no-save-model "$@" | tail -n 1; }
run --exp-name sps_vanilla
run --exp-name sps_crit_cost_only --crit --lambda-motif 0 --lambda-crit 0
run --exp-name sps_crit --crit
python benchmarks/summarize.py --pattern "runs/*__sps_*" --threshold 900
