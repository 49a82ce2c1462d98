#!/usr/bin/env bash
# Does criticality help on the paper's headline tasks? Recurrent PPO at its defaults, 1M steps,
# each variant against the vanilla runs of baselines.sh at the same defaults (heads on tanh(h):
# exp names ppo_vanilla_baseline_rtanh on the full-state tasks, ppo_vanilla_baseline on the masked
# ones). Two runs at a time, one thread
# each; a sweep skips finished runs and resumes interrupted ones, so any line can be rerun.
#
#   bash benchmarks/learning/headline.sh crit [SEEDS]             # --crit, both lambdas = DOSE (10)
#   bash benchmarks/learning/headline.sh lyapunov [SEEDS]         # --crit-mode lyapunov, target 0
#   bash benchmarks/learning/headline.sh paper [SEEDS]            # --crit at the paper's lambdas (30, 10); seed 1
#   bash benchmarks/learning/headline.sh inits [SEEDS]            # --init esn and meanfield, IDP and Walker2d
#   bash benchmarks/learning/headline.sh mountaincar [SEEDS]      # vanilla, crit, lyapunov: 300k steps, seeds 1-5
#   ENVS="InvertedDoublePendulum-v5" bash benchmarks/learning/headline.sh crit 1-3   # a subset; DRY_RUN=1 prints the runs
#
# DOSE is the largest dose neutral on InvertedPendulum at PPO's defaults in 100k steps, 10
# (results/criticality.md, "The dose at PPO's defaults" and "The dose with the heads on tanh(h)");
# over 1M steps it stops learning on IDP, Walker2d and HalfCheetah ("On the paper's headline
# tasks"), so DOSE=1 and DOSE=0.1 are measured too. The table, the aggregate
# and the per-seed record (benchmarks/recorded_headline.csv): python benchmarks/tables/headline.py --record
# The report over a task's runs:
#   python -m cleancrit.report runs/ --include "Walker2d-v5__ppo_*_headline*" \
#       "Walker2d-v5__ppo_vanilla_baseline_rtanh__*" --baseline ppo_vanilla_baseline_rtanh --out report/walker
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${2:-1-3}
STEPS=${STEPS:-1000000}
DOSE=${DOSE:-10}
TASKS=${ENVS:-"InvertedDoublePendulum-v5 Ant-v5 Walker2d-v5 HalfCheetah-v5 cleancrit/Walker2d-P-v5 cleancrit/HalfCheetah-P-v5"}

sweep() {  # sweep VARIANT SUFFIX ENVS... [-- flags]
  local variant=$1 suffix=$2; shift 2
  python -m cleancrit.sweep --algos ppo --variants "$variant" --seeds "$SEEDS" --total-timesteps "$STEPS" \
    --workers "${WORKERS:-2}" --threads-per-run 1 --runs-dir "${RUNS_DIR:-runs}" ${DRY_RUN:+--dry-run} --exp-suffix "_headline$suffix" --env-ids "$@"
}

case ${1:-} in
  crit) sweep motif+criticality "_d$DOSE" $TASKS -- --lambda-motif "$DOSE" --lambda-crit "$DOSE" ;;
  lyapunov) sweep lyapunov "" $TASKS ;;
  paper) SEEDS=${2:-1} sweep motif+criticality _paper $TASKS ;;
  inits) for init in esn meanfield; do
           sweep "$init" "" ${ENVS:-InvertedDoublePendulum-v5 Walker2d-v5}
         done ;;
  mountaincar) SEEDS=${2:-1-5} STEPS=300000
    sweep vanilla "" MountainCarContinuous-v0
    sweep motif+criticality "_d$DOSE" MountainCarContinuous-v0 -- --lambda-motif "$DOSE" --lambda-crit "$DOSE"
    sweep lyapunov "" MountainCarContinuous-v0 ;;
  *) echo "usage: $0 crit|lyapunov|paper|inits|mountaincar [SEEDS]   (env DOSE, ENVS, STEPS, WORKERS, RUNS_DIR)" >&2; exit 2 ;;
esac
