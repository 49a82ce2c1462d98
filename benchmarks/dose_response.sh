#!/usr/bin/env bash
# The regularizer's dose-response on InvertedPendulum-v5 with recurrent PPO at the project
# defaults, 150k steps: both lambdas equal to d, the shared Adam (Algorithm 1) unless a group
# says otherwise. Two queues run side by side (one run, one thread each), through cleancrit.sweep,
# so an interrupted queue continues where it stopped when started again.
#
#   bash benchmarks/dose_response.sh            # queues A and B, seeds 1-3
#   SEEDS=4-5 bash benchmarks/dose_response.sh  # more seeds of the same grid
#   bash benchmarks/dose_response.sh A          # one queue only
#   python -m cleancrit.report runs/ --include "InvertedPendulum-v5__ppo_*_dr*" --baseline ppo_vanilla_dr --out report/dose
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS=${SEEDS:-1-3}
STEPS=${STEPS:-150000}
RUNS_DIR=${RUNS_DIR:-runs}

sweep() {  # sweep VARIANT SUFFIX [flags to every run...]
  local variant=$1 suffix=$2; shift 2
  python -m cleancrit.sweep --algos ppo --env-ids InvertedPendulum-v5 --variants "$variant" \
    --seeds "$SEEDS" --total-timesteps "$STEPS" --workers 1 --threads-per-run 1 --runs-dir "$RUNS_DIR" \
    --exp-suffix "_dr$suffix" -- "$@"
}
dose() {  # dose D: both lambdas equal to D
  sweep motif+criticality "_d$1" --lambda-motif "$1" --lambda-crit "$1"
}

queue_A() {
  sweep vanilla ""
  dose 0.1
  dose 1
  dose 0.01
  sweep motif "_motif_d1" --lambda-motif 1          # the two terms alone at d = 1 and d = 0.03
  sweep motif "_motif_d0.03" --lambda-motif 0.03
}
queue_B() {
  sweep motif+criticality "_default"                 # the defaults (lambda_motif 30, lambda_crit 10)
  dose 0.3
  dose 0.03
  dose 0.001
  sweep criticality "_crit_d1" --lambda-crit 1
  sweep criticality "_crit_d0.03" --lambda-crit 0.03
}

case ${1:-both} in
  A) queue_A ;;
  B) queue_B ;;
  both) queue_A & queue_B & wait ;;
  *) echo "usage: $0 [A|B]" >&2; exit 2 ;;
esac
