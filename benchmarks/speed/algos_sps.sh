#!/usr/bin/env bash
# Steps per second of each algorithm at its defaults (N = 512) on
# InvertedPendulum-v5, vanilla and --crit, one thread. Off-policy: the rate while learning
# (charts/SPS_learning, after a 1000-step random warm-up; one update per step at the
# defaults). VPG: charts/SPS over 3 rollouts of 8 x 256 steps.
# Usage: bash benchmarks/speed/algos_sps.sh [off-policy learning steps]
set -euo pipefail
cd "$(dirname "$0")/../.."
learn=${1:-100}
export OMP_NUM_THREADS=1
for variant in "" "--crit"; do
  python algos/vpg_crit.py --total-timesteps 6144 --exp-name "sps_vpg${variant:+_crit}" $variant > /dev/null
  for algo in ddpg td3 sac; do
    python algos/${algo}_crit.py --learning-starts 1000 --total-timesteps $((1000 + learn)) --log-every 10 \
      --exp-name "sps_${algo}${variant:+_crit}" $variant > /dev/null
  done
done
python - <<'PY'
import glob
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
print("| algorithm | variant | SPS |\n|-|-|-|")
for run in sorted(glob.glob("runs/InvertedPendulum-v5__sps_*")):
    if run.split("__")[1].split("_")[1] not in ("vpg", "ddpg", "td3", "sac"):
        continue  # other benchmarks' runs
    ea = EventAccumulator(run); ea.Reload()
    tag = "charts/SPS_learning" if "charts/SPS_learning" in ea.Tags()["scalars"] else "charts/SPS"
    name = run.split("__")[1]
    print(f"| {name.split('_')[1]} | {'--crit' if name.endswith('_crit') else 'vanilla'} | {ea.Scalars(tag)[-1].value:.1f} |")
PY
