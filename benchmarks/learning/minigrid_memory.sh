#!/usr/bin/env bash
# Success rate on MiniGrid-MemoryS7-v0 after 500k steps, vanilla and
# --crit (seed 1, the two runs side by side with one thread each).
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-500000}
export OMP_NUM_THREADS=1
mkdir -p benchmarks/logs
python algos/ppo_crit.py --env-id MiniGrid-MemoryS7-v0 --total-timesteps "$steps" > benchmarks/logs/minigrid_vanilla.log 2>&1 &
python algos/ppo_crit.py --env-id MiniGrid-MemoryS7-v0 --total-timesteps "$steps" --crit > benchmarks/logs/minigrid_crit.log 2>&1
wait
python benchmarks/tables/summarize.py --pattern "runs/MiniGrid-MemoryS7-v0__*" --threshold 0.5 --success
