#!/usr/bin/env bash
# The learning check a change of PPO's defaults must pass: vanilla recurrent PPO with FLAGS
# against today's defaults on InvertedPendulum-v5 (100k steps, score 900) and
# cleancrit/CartPoleNoVel-v1 (150k steps, score 475, 4 epochs, entropy 0.01), seeds 1-5, the two
# side by side (one run each, one thread), on the same machine and code.
#
#   bash benchmarks/learning/default_check.sh SUFFIX FLAGS...   # e.g. _rtanh --readout tanh
#   python benchmarks/tables/seed_intervals.py --pattern "runs/InvertedPendulum-v5__ppo_vanilla_dc*" --threshold 900 --per-seed --record
#   python benchmarks/tables/seed_intervals.py --pattern "runs/cleancrit-CartPoleNoVel-v1__ppo_vanilla_dc*" --threshold 475 --per-seed --record
#
# Exp names: ppo_vanilla_dc (today's defaults) and ppo_vanilla_dc<SUFFIX>. A sweep skips
# finished runs, so a rerun continues.
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 2 ] || { echo "usage: $0 SUFFIX FLAGS..." >&2; exit 2; }
suffix=$1; shift
RUNS=${RUNS_DIR:-runs}

sweep() {  # sweep ENV STEPS SUFFIX [flags...]
  local env=$1 steps=$2 sfx=$3; shift 3
  python -m cleancrit.sweep --algos ppo --env-ids "$env" --variants vanilla --seeds "${SEEDS:-1-5}" \
    --total-timesteps "$steps" --workers 1 --threads-per-run 1 --runs-dir "$RUNS" --exp-suffix "_dc$sfx" \
    -- --checkpoint-every 0 "$@"
}

CARTPOLE=(--update-epochs 4 --ent-coef 0.01)
sweep InvertedPendulum-v5 100000 "" & sweep InvertedPendulum-v5 100000 "$suffix" "$@" & wait
sweep cleancrit/CartPoleNoVel-v1 150000 "" "${CARTPOLE[@]}" &
sweep cleancrit/CartPoleNoVel-v1 150000 "$suffix" "${CARTPOLE[@]}" "$@" &
wait
