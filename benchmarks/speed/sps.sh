#!/usr/bin/env bash
# Steps per second of PPO at N = 512, default settings, one thread
# per run, same run length. Runs go in pairs, side by side on the two cores, so that both
# runs of a pair see the same machine: this host's speed drifts by tens of percent over
# minutes (a vanilla run measured 682 and, 12 minutes later, 409 SPS alone on an idle machine).
#   pair 1: vanilla beside --crit with both lambdas 0 (pays the full regularizer cost but
#           learns exactly like vanilla, so both see the same episodes: the clean cost ratio);
#   pair 2: vanilla beside --crit with its defaults.
# Usage: bash benchmarks/speed/sps.sh [total_timesteps]
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-61440}
export OMP_NUM_THREADS=1
run() { python algos/ppo_crit.py --total-timesteps "$steps" --threads 1 --no-save-model "$@" | tail -n 1; }
run --exp-name sps_vanilla_pair1 & run --exp-name sps_crit_cost_only --crit --lambda-motif 0 --lambda-crit 0; wait
run --exp-name sps_vanilla_pair2 & run --exp-name sps_crit --crit; wait
python benchmarks/tables/summarize.py --pattern "runs/*__sps_*" --threshold 900
