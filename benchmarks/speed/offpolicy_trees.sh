#!/usr/bin/env bash
# charts/SPS_learning of the off-policy scripts at --preset cpu in two trees, side by side (one
# thread each, the same seed and flags), so both see the same machine: OLD_TREE (e.g. a
# `git worktree` of an earlier commit) against this tree. ROUNDS pairs per algorithm.
#
#   git worktree add --detach /tmp/old de36ed5 && bash benchmarks/speed/offpolicy_trees.sh /tmp/old [flags]
#   ALGOS=td3 ROUNDS=3 LEARN=2000 bash benchmarks/speed/offpolicy_trees.sh /tmp/old --crit
set -euo pipefail
OLD=$(cd "$1" && pwd); shift
NEW=$(cd "$(dirname "$0")/../.." && pwd)
LEARN=${LEARN:-1000}
work=$(mktemp -d)
for algo in ${ALGOS:-ddpg td3 sac}; do
  for round in $(seq "${ROUNDS:-2}"); do
    for tree in old new; do
      root=$OLD; [ $tree = new ] && root=$NEW
      (cd "$work" && PYTHONPATH=$root OMP_NUM_THREADS=1 python "$root/algos/${algo}_crit.py" --preset cpu \
         --learning-starts 1000 --total-timesteps $((1000 + LEARN)) --log-every 100 --eval-every 0 \
         --checkpoint-every 0 --no-save-model --threads 1 --exp-name "${algo}_${tree}_$round" "$@" > /dev/null) &
    done
    wait
  done
done
python - "$work" <<'PY'
import glob, statistics, sys
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
rates = {}
for run in sorted(glob.glob(f"{sys.argv[1]}/runs/*")):
    algo, tree, _ = run.split("__")[1].split("_")
    ea = EventAccumulator(run).Reload()
    rates.setdefault(algo, {}).setdefault(tree, []).append(ea.Scalars("charts/SPS_learning")[-1].value)
print("| algorithm | old SPS_learning | new SPS_learning | new / old (pair by pair) |\n|-|-|-|-|")
for algo, r in rates.items():
    ratios = [n / o for o, n in zip(r["old"], r["new"])]
    print(f"| {algo} | {' '.join(f'{v:.1f}' for v in r['old'])} | {' '.join(f'{v:.1f}' for v in r['new'])} "
          f"| {' '.join(f'{v:.2f}' for v in ratios)} (median {statistics.median(ratios):.2f}) |")
PY
rm -rf "$work"
