#!/usr/bin/env bash
# What holds recurrent TD3 back on full-state HalfCheetah-v5? One flag changed at a time against
# the competence study's recurrent agent (offpolicy_competence.sh), 100k steps, --preset cpu,
# through cleancrit.sweep, WORKERS runs at a time (2), one thread each; finished runs are skipped.
# ENV_ID picks the task (HalfCheetah-v5; cleancrit/HalfCheetah-P-v5 asks whether a probe keeps
# what memory gives on the masked task).
#
#   bash benchmarks/learning/offpolicy_competence_probes.sh [PROBES] [SEEDS]   # default: all, seed 1
#   python benchmarks/tables/long_state.py runs/<run_name>   # the actor's |h| along an episode
#   python benchmarks/tables/summarize.py --pattern "runs/HalfCheetah-v5__td3_vanilla_competence*" --at 30000 50000 100000
#   python benchmarks/tables/competence.py --record   # lists the probes apart from the study
#
# Each probe is an exp name td3_vanilla_competence_probe_<name>:
#   nomem     --no-memory: every core's state zeroed before each step, no previous action
#   wlr0.1    --recurrent-lr-scale 0.1: the actor's W learns at a tenth of the heads' rate
#   tanhcell  --cell tanh: the actor's core h' = tanh(W h + U x + b), bounded, instead of residual
set -euo pipefail
cd "$(dirname "$0")/../.."
PROBES=${1:-nomem wlr0.1 tanhcell}
SEEDS=${2:-1}
declare -A FLAGS=(
  [nomem]="--no-memory"
  [wlr0.1]="--recurrent-lr-scale 0.1"
  [tanhcell]="--cell tanh"
)
probe() {  # probe NAME FLAGS...: one sweep arm
  local name=$1; shift
  python -m cleancrit.sweep --algos td3 --variants vanilla --seeds "$SEEDS" --total-timesteps "${STEPS:-100000}" \
    --workers 1 --threads-per-run 1 --runs-dir "${RUNS_DIR:-runs}" ${DRY_RUN:+--dry-run} \
    --exp-suffix "_competence_probe_$name" --env-ids "${ENV_ID:-HalfCheetah-v5}" -- --preset cpu "$@"
}
export -f probe
export SEEDS STEPS RUNS_DIR DRY_RUN ENV_ID
for name in $PROBES; do
  [ -n "${FLAGS[$name]+x}" ] || { echo "unknown probe '$name' (known: ${!FLAGS[*]})" >&2; exit 2; }
done
for name in $PROBES; do echo "$name ${FLAGS[$name]}"; done | xargs -P "${WORKERS:-2}" -L 1 bash -c 'probe "$@"' _
