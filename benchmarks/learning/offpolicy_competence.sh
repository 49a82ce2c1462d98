#!/usr/bin/env bash
# Can recurrent TD3 and SAC at --preset cpu learn locomotion, and does memory help where it must?
# On HalfCheetah-v5 and cleancrit/HalfCheetah-P-v5 (positions only), 300k steps: the recurrent
# agent beside its feed-forward yardstick (learning/offpolicy_mlp_reference.py, CleanRL's
# settings) and, on the masked task, beside --no-memory. Through cleancrit.sweep, WORKERS runs at
# a time (2), one thread each; finished runs are skipped, so a rerun continues.
#
#   bash benchmarks/learning/offpolicy_competence.sh [ALGOS] [SEEDS]   # default "td3 sac" 1-3
#   python -m cleancrit.report runs/ --include "*HalfCheetah*__*_competence*" "*HalfCheetah*__*_mlp_reference*" --out report/competence
#   python benchmarks/tables/competence.py [--record]   # the table and its verdicts; per-seed rows
#
# Exp names: <algo>_vanilla_competence, <algo>_vanilla_competence_nomem, <algo>_mlp_reference.
set -euo pipefail
cd "$(dirname "$0")/../.."
ALGOS=${1:-td3 sac}
SEEDS=${2:-1-3}
STEPS=${STEPS:-300000}
RUNS=${RUNS_DIR:-runs}
TASKS="HalfCheetah-v5 cleancrit/HalfCheetah-P-v5"
mkdir -p "$RUNS"

sweep() {  # sweep ALGO SUFFIX ENVS... [-- flags]
  local algo=$1 suffix=$2; shift 2
  python -m cleancrit.sweep --algos "$algo" --variants vanilla --seeds "$SEEDS" --total-timesteps "$STEPS" \
    --workers "${WORKERS:-2}" --threads-per-run 1 --runs-dir "$RUNS" ${DRY_RUN:+--dry-run} \
    --exp-suffix "_competence$suffix" --env-ids "$@"
}

reference() {  # reference ALGO ENV SEED: one yardstick run, unless it finished before
  local algo=$1 env=$2 seed=$3 tag=${2//\//-}
  ls -d "$RUNS/${tag}__${algo}_mlp_reference__${seed}__"*/done.json > /dev/null 2>&1 && return
  local cmd=(python benchmarks/learning/offpolicy_mlp_reference.py --algo "$algo" --env-id "$env" --seed "$seed"
    --total-timesteps "$STEPS" --runs-dir "$RUNS")
  if [ -n "${DRY_RUN:-}" ]; then echo "${cmd[*]}"; else OMP_NUM_THREADS=1 "${cmd[@]}" > "$RUNS/${algo}_reference_${tag}_$seed.log" 2>&1; fi
}
export -f reference
export RUNS STEPS DRY_RUN

seeds=$(python -c "import sys; from cleancrit.sweep import parse_seeds; print(*parse_seeds(sys.argv[1]))" "$SEEDS")
for algo in $ALGOS; do
  sweep "$algo" "" $TASKS -- --preset cpu
  sweep "$algo" _nomem cleancrit/HalfCheetah-P-v5 -- --preset cpu --no-memory
  for env in $TASKS; do for seed in $seeds; do echo "$algo $env $seed"; done; done |
    xargs -P "${WORKERS:-2}" -L 1 bash -c 'reference "$@"' _
done
