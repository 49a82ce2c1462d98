#!/usr/bin/env bash
# The regularizer's dose-response on InvertedPendulum-v5 with recurrent PPO at the project
# defaults, 150k steps. Each group is one cleancrit.sweep over seeds (one run at a time, one
# thread); `all` runs every group on seeds 1-5, two groups side by side. A sweep skips runs
# that finished and resumes interrupted ones, so any command here can be rerun to continue.
#
#   bash benchmarks/learning/dose_response.sh all                 # the whole grid, seeds 1-5
#   bash benchmarks/learning/dose_response.sh d0.1 1-3            # one group, seeds 1-3
#   ENV_ID=cleancrit/CartPoleNoVel-v1 STEPS=200000 bash benchmarks/learning/dose_response.sh lyapunov 1-5 \
#       --update-epochs 4 --ent-coef 0.01                # another task (flags go to every run)
#   EXP_TAG=_v2 bash benchmarks/learning/dose_response.sh vanilla 1-3   # a second series (exp names end _v2)
#   python -m cleancrit.report runs/ --include "InvertedPendulum-v5__ppo_*_dr*" \
#       --baseline ppo_vanilla_dr --out report/dose
#
# Groups: vanilla; d<D> (both lambdas = D, shared Adam: the paper's Algorithm 1); default
# (lambda_motif 30, lambda_crit 10); motif_d<D> / crit_d<D> (one term alone at dose D);
# eq18_<G> (group G with the literal Eq. 18 gradient); sgd<S> (both lambdas 1, W stepped on
# the regularizer alone by plain gradient descent with step size S, so the dose is linear in S);
# lyapunov[T] (the global mode, --crit-mode lyapunov, target T, default 0).
# Every run keeps the critic the study's first seeds ran with, a 512-unit tanh RNN (PPO's default
# is a 128-unit mlp critic since), unless CRITIC says otherwise: CRITIC="" runs PPO's defaults.
# The dose at PPO's defaults (W at 0.1x the rate, the mlp critic), 100k steps, against the
# vanilla seeds 1-5 of results/ppo_learning.md's _wlr01check:
#   printf '%s\n' d0.01 d0.03 d0.1 d0.3 d1 d3 d10 default | CRITIC="" STEPS=100000 EXP_TAG=_defaults \
#       xargs -P 2 -I G bash benchmarks/learning/dose_response.sh G 1-5
# The same with the heads on tanh(h), against default_check.sh's ppo_vanilla_dc_rtanh:
#   printf '%s\n' d10 default | CRITIC="" STEPS=100000 EXP_TAG=_defaults_rtanh \
#       xargs -P 2 -I G bash benchmarks/learning/dose_response.sh G 1-5 --readout tanh
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${STEPS:-150000}
ENV_ID=${ENV_ID:-InvertedPendulum-v5}
RUNS_DIR=${RUNS_DIR:-runs}
DOSES="0.001 0.01 0.03 0.1 0.3 1"
GROUPS_ALL="vanilla default $(for d in $DOSES; do printf 'd%s ' "$d"; done)motif_d0.03 crit_d0.03 motif_d1 crit_d1 eq18_default eq18_d0.1"

sweep() {  # sweep SEEDS VARIANT SUFFIX [flags to every run...]
  local seeds=$1 variant=$2 suffix=$3; shift 3
  python -m cleancrit.sweep --algos ppo --env-ids "$ENV_ID" --variants "$variant" \
    --seeds "$seeds" --total-timesteps "$STEPS" --workers 1 --threads-per-run 1 --runs-dir "$RUNS_DIR" \
    --exp-suffix "_dr${suffix:+_$suffix}${EXP_TAG:-}" -- ${CRITIC---critic-cell tanh --critic-hidden-size 512} "$@"
}

group() {  # group NAME SEEDS [extra flags]
  local name=$1 seeds=$2; shift 2
  case $name in
    vanilla) sweep "$seeds" vanilla "" "$@" ;;
    default) sweep "$seeds" motif+criticality default "$@" ;;
    d*) sweep "$seeds" motif+criticality "$name" --lambda-motif "${name#d}" --lambda-crit "${name#d}" "$@" ;;
    motif_d*) sweep "$seeds" motif "$name" --lambda-motif "${name#motif_d}" "$@" ;;
    crit_d*) sweep "$seeds" criticality "$name" --lambda-crit "${name#crit_d}" "$@" ;;
    eq18_*) local base=${name#eq18_}
            if [ "$base" = default ]; then sweep "$seeds" motif+criticality "$name" --crit-grad eq18 "$@"
            else sweep "$seeds" motif+criticality "$name" --lambda-motif "${base#d}" --lambda-crit "${base#d}" \
                   --crit-grad eq18 "$@"; fi ;;
    lyapunov*) local target=${name#lyapunov}  # lyapunov (target 0) or lyapunov-0.05
            sweep "$seeds" lyapunov "$name" --lyap-target "${target:-0}" "$@" ;;
    sgd*) sweep "$seeds" motif+criticality "$name" --lambda-motif 1 --lambda-crit 1 --reg-optimizer sgd \
            --reg-sgd-lr "${name#sgd}" "$@" ;;
    *) echo "unknown group $name" >&2; return 2 ;;
  esac
}

if [ "${1:-}" = all ]; then
  printf '%s\n' $GROUPS_ALL | xargs -P 2 -I G bash "$0" G "${2:-1-5}"
elif [ $# -ge 2 ]; then
  group "$@"
else
  echo "usage: $0 all [SEEDS] | $0 GROUP SEEDS [flags]   (groups: $GROUPS_ALL sgd<S>)" >&2
  exit 2
fi
