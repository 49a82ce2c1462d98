#!/usr/bin/env bash
# Fig. 8: VPG, DDPG, TD3 and SAC on InvertedPendulum-v5, vanilla, --crit at the defaults, --crit
# with both lambdas 0.01, and --crit-mode lyapunov; the statistic is the return at 50% of training
# against vanilla (the paper: VPG +21.66%, DDPG +61.86%, TD3 +70.15%, SAC +14.93%, 20 runs).
# VPG at its defaults for 200k steps; DDPG, TD3 and SAC at --preset cpu for 100k steps, so that
# their vanilla runs are also the stability check (does a run that reached 900 stay above 500?).
# Through cleancrit.sweep, WORKERS runs at a time (2), one thread each; finished runs are skipped.
#
#   bash benchmarks/learning/fig8.sh [ALGOS] [SEEDS]          # default "vpg ddpg td3 sac" 1-5
#   python -m cleancrit.report runs/ --include "InvertedPendulum-v5__vpg_*_fig8*" --baseline vpg_vanilla_fig8 \
#       --out report/fig8_vpg   # --baseline: the 0.01 dose's exp name has no vanilla of its own
#   python benchmarks/tables/stability.py "runs/InvertedPendulum-v5__td3_*_fig8*" --record   # and sac_, ddpg_, vpg_
#   python benchmarks/tables/fig8.py   # the 50% change from the runs on disk and the recorded ones
#
# Exp names: <algo>_<variant>_fig8, the 0.01 dose <algo>_motif+criticality_fig8_d0.01.
set -euo pipefail
cd "$(dirname "$0")/../.."
ALGOS=${1:-vpg ddpg td3 sac}
SEEDS=${2:-1-5}

sweep() {  # sweep ALGO SUFFIX VARIANTS... [-- flags]
  local algo=$1 suffix=$2; shift 2
  local steps=100000 preset=(--preset cpu)
  [ "$algo" = vpg ] && steps=200000 preset=()
  python -m cleancrit.sweep --algos "$algo" --env-ids InvertedPendulum-v5 --seeds "$SEEDS" \
    --total-timesteps "$steps" --workers "${WORKERS:-2}" --threads-per-run 1 --runs-dir "${RUNS_DIR:-runs}" \
    ${DRY_RUN:+--dry-run} --exp-suffix "_fig8$suffix" --variants "$@" "${preset[@]}"
}

for algo in $ALGOS; do
  sweep "$algo" "" vanilla motif+criticality lyapunov --
  sweep "$algo" _d0.01 motif+criticality -- --lambda-motif 0.01 --lambda-crit 0.01
done
