#!/usr/bin/env bash
# Steps per second of ppo_crit.py on ALE/Pong-v5 (N = 512, default
# settings, one thread per run), vanilla beside --crit on the two cores (this host's speed
# drifts over minutes, so the two runs share the same machine time; see sps.sh).
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-8192}
export OMP_NUM_THREADS=1
run() { python algos/ppo_crit.py --env-id ALE/Pong-v5 --total-timesteps "$steps" --threads 1 --no-save-model "$@" 2>&1 | grep "^step" | tail -n 1; }
run --exp-name pong_sps & run --exp-name pong_sps_crit --crit; wait
