#!/usr/bin/env bash
# Does a change leave training unchanged? Tiny fixed-seed --crit runs of all five algorithms
# (the regularizer on every update, diagnostics often) in OLD_TREE (e.g. a `git worktree` of
# the commit before) and in this tree, then benchmarks/checks/compare_runs.py on each pair: every
# model.pt tensor and every TensorBoard scalar but the SPS must be bit-identical.
#
#   git worktree add --detach /tmp/old HEAD~3 && bash benchmarks/checks/same_results.sh /tmp/old [flags]
#   ALGOS="ppo vpg" bash benchmarks/checks/same_results.sh /tmp/old --crit-mode lyapunov
#   RTOL=1e-4 ALGOS=td3 bash benchmarks/checks/same_results.sh /tmp/old   # equal up to rounding only
set -euo pipefail
OLD=$(cd "$1" && pwd); shift
NEW=$(cd "$(dirname "$0")/../.." && pwd)
OFF="--total-timesteps 1200 --learning-starts 900 --hidden-size 16 --critic-hidden-size 8 --batch-size 4
     --seq-len 4 --burn-in 2 --log-every 100 --diag-every 200 --train-every 2 --eval-every 0"
VPG="--total-timesteps 2048 --num-envs 2 --num-steps 128 --seq-len 16 --hidden-size 16 --num-minibatches 2
     --vf-epochs 2 --diag-every 2"
PPO="--total-timesteps 2048 --num-envs 2 --num-steps 128 --hidden-size 32 --num-minibatches 2
     --update-epochs 2 --diag-every 1"
work=$(mktemp -d)
status=0
for algo in ${ALGOS:-ppo vpg ddpg td3 sac}; do
  case $algo in ppo) flags=$PPO ;; vpg) flags=$VPG ;; *) flags=$OFF ;; esac
  for tree in old new; do
    root=$OLD; [ $tree = new ] && root=$NEW
    mkdir -p "$work/$algo/$tree"
    (cd "$work/$algo/$tree" && PYTHONPATH=$root OMP_NUM_THREADS=1 python "$root/algos/${algo}_crit.py" $flags \
       --crit --reg-every 1 --exp-name same --threads 1 "$@" > log 2>&1) &
  done
  wait
  echo -n "$algo: "
  python "$NEW/benchmarks/checks/compare_runs.py" "$work/$algo/old/runs/*" "$work/$algo/new/runs/*" ${RTOL:-} || status=1
done
rm -rf "$work"
exit $status
