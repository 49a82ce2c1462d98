#!/usr/bin/env bash
# Issue 3, criterion 3: steps per second of ppo_crit.py on ALE/Pong-v5 (N = 512, default
# settings, one thread), vanilla then --crit, one after the other.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-8192}
export OMP_NUM_THREADS=1
for variant in "" "--crit"; do
  python algos/ppo_crit.py --env-id ALE/Pong-v5 --total-timesteps "$steps" --threads 1 \
    --no-save-model --exp-name "pong_sps${variant:+_crit}" $variant 2>&1 | grep "^step" | tail -n 1
done
