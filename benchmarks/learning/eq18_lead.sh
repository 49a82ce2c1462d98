#!/usr/bin/env bash
# The literal Eq. 18 at the default lambdas (--crit --crit-grad eq18) against vanilla, and why.
# Recurrent PPO at today's defaults; every group is one cleancrit.sweep with one worker and one
# thread, and two groups run side by side, so seed k of one group runs beside seed k of the other.
#
#   bash benchmarks/learning/eq18_lead.sh ip         # InvertedPendulum-v5, 100k steps: vanilla | eq18
#   bash benchmarks/learning/eq18_lead.sh cartpole   # cleancrit/CartPoleNoVel-v1, 150k steps, 4 epochs, entropy 0.01
#   bash benchmarks/learning/eq18_lead.sh ablations  # InvertedPendulum-v5: criticality_eq18 | mutual, then motif
#   SEEDS=1-3 RUNS_DIR=/tmp/r bash benchmarks/learning/eq18_lead.sh ip
#   python benchmarks/tables/paired.py --env-id InvertedPendulum-v5 --threshold 900 \
#       --baseline ppo_vanilla_eq18lead --include "*_eq18lead"   # the paired tables
#
# The mutual-pair control (--crit-mode mutual) uses --lambda-mutual 500: at the core's init its
# gradient's off-diagonal norm matches the default eq18 regularizer's (benchmarks/results/eq18.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
export SEEDS=${SEEDS:-1-10} RUNS_DIR=${RUNS_DIR:-runs}

sweep() {  # sweep ENV STEPS VARIANT [flags to every run...]
  local env=$1 steps=$2 variant=$3; shift 3
  [ "$variant" = mutual ] && set -- --lambda-mutual 500 "$@"
  python -m cleancrit.sweep --algos ppo --env-ids "$env" --variants "$variant" --seeds "$SEEDS" \
    --total-timesteps "$steps" --workers 1 --threads-per-run 1 --runs-dir "$RUNS_DIR" \
    --exp-suffix _eq18lead -- --checkpoint-every 0 "$@"
}
export -f sweep

side_by_side() {  # side_by_side ENV STEPS [flags] < variants, one a line
  xargs -P 2 -I {} bash -c 'sweep "$@"' _ "$1" "$2" {} "${@:3}"
}

case ${1:-} in
  ip) printf '%s\n' vanilla eq18 | side_by_side InvertedPendulum-v5 100000 ;;
  cartpole) printf '%s\n' vanilla eq18 | side_by_side cleancrit/CartPoleNoVel-v1 150000 --update-epochs 4 --ent-coef 0.01 ;;
  ablations) printf '%s\n' criticality_eq18 mutual motif | side_by_side InvertedPendulum-v5 100000 ;;
  *) echo "usage: $0 ip | cartpole | ablations" >&2; exit 2 ;;
esac
