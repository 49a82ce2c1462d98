#!/usr/bin/env bash
# The paper's own settings and core (--preset paper: Section 5.1, PyTorch's init with no
# self-weight override, dt = 1, Eq. 18 on every minibatch) for recurrent PPO on
# InvertedPendulum-v5: vanilla against motif+criticality, and the two one-term ablations; and
# the project's defaults with one piece of the paper's core each (deviations), vanilla.
# One sweep per group (one run at a time, one thread); rerunning a command continues it.
#
#   bash benchmarks/learning/replication.sh paper 1-5 [STEPS]        # vanilla and motif+criticality
#   VARIANTS=vanilla bash benchmarks/learning/replication.sh paper 1  # one of them
#   bash benchmarks/learning/replication.sh ablations 1-3 [STEPS]    # motif only, criticality only
#   bash benchmarks/learning/replication.sh input_rnn 1-3            # project defaults, PyTorch's RNN init for U
#   bash benchmarks/learning/replication.sh no_self_weight 1-3       # project defaults, the init's own diagonal
#   python -m cleancrit.report runs/ --include "InvertedPendulum-v5__ppo_*_paper*" --out report/paper
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS_DIR=${RUNS_DIR:-runs}
# every run keeps the critic the first seeds ran with, a 512-unit tanh RNN (PPO's default is a
# 128-unit mlp critic since)
sweep() {  # sweep SEEDS STEPS SUFFIX VARIANTS... -- FLAGS...
  local seeds=$1 steps=$2 suffix=$3; shift 3
  python -m cleancrit.sweep --algos ppo --env-ids InvertedPendulum-v5 --seeds "$seeds" --total-timesteps "$steps" \
    --workers 1 --threads-per-run 1 --runs-dir "$RUNS_DIR" --exp-suffix "$suffix" --variants "$@"
}
seeds=${2:-1-3}
case ${1:-} in
  paper) sweep "$seeds" "${3:-500000}" _paper ${VARIANTS:-vanilla motif+criticality} -- --preset paper --critic-cell tanh --critic-hidden-size 512 ;;
  ablations) sweep "$seeds" "${3:-500000}" _paper motif criticality -- --preset paper --critic-cell tanh --critic-hidden-size 512 ;;
  input_rnn) sweep "$seeds" "${3:-150000}" _dev_input_rnn vanilla -- --critic-cell tanh --critic-hidden-size 512 --input-init rnn ;;
  no_self_weight) sweep "$seeds" "${3:-150000}" _dev_no_self_weight vanilla -- --critic-cell tanh --critic-hidden-size 512 --self-weight None ;;
  *) echo "usage: $0 paper|ablations|input_rnn|no_self_weight [SEEDS] [STEPS]" >&2; exit 2 ;;
esac
