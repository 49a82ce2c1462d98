#!/usr/bin/env bash
# Recurrent PPO at its defaults against the feed-forward reference with CleanRL's settings
# (benchmarks/learning/ppo_mlp_reference.py) on the paper's headline MuJoCo tasks, 1M steps, and recurrent
# PPO against --no-memory on the masked ones. Two runs at a time, one thread each; a sweep skips
# finished runs, so any line can be rerun to continue.
#
#   bash benchmarks/learning/baselines.sh full [SEEDS]      # recurrent PPO, five full-state tasks
#   bash benchmarks/learning/baselines.sh reference [SEEDS] # the feed-forward reference on the same tasks
#   bash benchmarks/learning/baselines.sh masked [SEEDS]    # -P / -V tasks: recurrent and --no-memory (ENVS: a subset)
#   bash benchmarks/learning/baselines.sh variant SEEDS SUFFIX FLAGS...   # recurrent PPO with FLAGS, as _baselineSUFFIX
#   bash benchmarks/learning/baselines.sh pairs SEEDS SUFFIX FLAGS...     # the same beside the reference, seed by seed
#   STEPS=150000 RUNS_DIR=runs_probe ENVS=HalfCheetah-v5 bash benchmarks/learning/baselines.sh full 1-3   # a probe, apart
#
# The HalfCheetah probe (150k steps, seeds 1-3, results/ppo_learning.md "Baselines"):
#   export STEPS=150000 RUNS_DIR=runs_probe ENVS=HalfCheetah-v5
#   bash benchmarks/learning/baselines.sh full 1-3; bash benchmarks/learning/baselines.sh reference 1-3
#   bash benchmarks/learning/baselines.sh variant 1-3 _nomem --no-memory
#   bash benchmarks/learning/baselines.sh variant 1-3 _tkl02 --target-kl 0.02
#   bash benchmarks/learning/baselines.sh variant 1-3 _wlr01 --recurrent-lr-scale 0.1
#   python benchmarks/tables/baselines.py --record        # the table, and the seeds into recorded_baselines.csv
#
# Walker2d at 1M without memory (is the recurrence its gap?), and without memory at the
# reference's rollout (1 env x 2048 steps) and minibatch size (32 of 64 steps):
#   export ENVS=Walker2d-v5 WORKERS=1
#   bash benchmarks/learning/baselines.sh variant 1 _nomem --no-memory &
#   bash benchmarks/learning/baselines.sh variant 1 _nomem_rollout1x2048 --no-memory --num-envs 1 --num-steps 2048 \
#       --num-minibatches 32 &
#   wait
#
# What the heads read (results/ppo_learning.md "What the heads read"), Walker2d at 1M:
#   export ENVS=Walker2d-v5 WORKERS=1
#   bash benchmarks/learning/baselines.sh variant 1 _rtanh --readout tanh &
#   bash benchmarks/learning/baselines.sh variant 1 _celltanh --cell tanh &
#   wait
#   bash benchmarks/learning/baselines.sh variant 2 _rtanh --readout tanh &
#   bash benchmarks/learning/baselines.sh variant 3 _rtanh --readout tanh &
#   wait
#   bash benchmarks/learning/baselines.sh variant 2 _celltanh --cell tanh &
#   bash benchmarks/learning/baselines.sh variant 3 _celltanh --cell tanh &
#   wait
#   bash benchmarks/learning/baselines.sh variant 2 _nomem --no-memory --readout state &  # as seed 1 ran
#   bash benchmarks/learning/baselines.sh variant 3 _nomem --no-memory --readout state &
#   wait
#   ENVS=HalfCheetah-v5 bash benchmarks/learning/baselines.sh variant 1 _rtanh --readout tanh &  # then seed 2
#   ENVS=InvertedDoublePendulum-v5 bash benchmarks/learning/baselines.sh variant 1 _rtanh --readout tanh &
#   wait
#
# A KL stop on Walker2d at 1M (results/ppo_learning.md "Walker2d's seed 3 at 1M"), seeds 1-3:
#   ENVS=Walker2d-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant SEED _rtanh_tkl03 --target-kl 0.03
# Why Ant fails (results/ppo_learning.md "Why Ant fails"), seed 1 at 1M, two at a time, then
# each final agent's reward terms per step:
#   export ENVS=Ant-v5 WORKERS=1
#   bash benchmarks/learning/baselines.sh variant 1 _nomem --no-memory &
#   bash benchmarks/learning/baselines.sh variant 1 _rtanh_mb32 --readout tanh --num-minibatches 32 &
#   wait
#   bash benchmarks/learning/baselines.sh variant 1 _rtanh_head0125 --readout tanh --head-lr-scale 0.125 &
#   bash benchmarks/learning/baselines.sh variant 1 _rtanh_n64 --readout tanh --hidden-size 64 &
#   wait
#   for run in runs/Ant-v5__ppo_vanilla_baseline_*__1__*; do python -m cleancrit.evaluate "$run" --episodes 10; done
# Ant at seeds 2-3 (results/ppo_learning.md "Ant at seeds 1-3"), each line beside another, then
# the KL stop at N = 512 and how far each update moves the policy:
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant SEED _rtanh --readout tanh
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant SEED _rtanh_n64 --readout tanh --hidden-size 64
#   ENVS=Ant-v5 bash benchmarks/learning/baselines.sh reference SEED
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant 1 _rtanh_tkl02 --readout tanh --target-kl 0.02
#   python benchmarks/tables/spans.py --pattern "runs/Ant-v5__*"
#   python benchmarks/tables/policy_step.py runs/Ant-v5__ppo_vanilla_baseline_*   # each weight group's reach
# N = 512 with the head's and W's rates scaled to N = 64's reach per step (1/8 each), seeds 1-2 side by side:
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant SEED _rtanh_head0125_wlr00125 --readout tanh \
#       --head-lr-scale 0.125 --recurrent-lr-scale 0.0125
#   bash benchmarks/learning/default_check.sh _wscaled --head-lr-scale 0.125 --recurrent-lr-scale 0.0125  # small tasks
#   bash benchmarks/learning/default_check.sh _head0125 --head-lr-scale 0.125 &   # each half, side by side
#   bash benchmarks/learning/default_check.sh _wlr00125 --recurrent-lr-scale 0.0125 &
# Each half on Ant, seed by seed beside another run:
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant 1 _rtanh_wlr00125 --readout tanh --recurrent-lr-scale 0.0125
#   ENVS=Ant-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant 2 _rtanh_head0125 --readout tanh --head-lr-scale 0.125
# The masked tasks, a seed's two runs side by side (results/ppo_learning.md "Memory on masked MuJoCo"):
#   ENVS=cleancrit/Hopper-P-v5 WORKERS=1 bash benchmarks/learning/baselines.sh full SEED
#   ENVS=cleancrit/Hopper-P-v5 WORKERS=1 bash benchmarks/learning/baselines.sh variant SEED _nomem --no-memory
# What the masked tasks' cores carry of the hidden velocities (results/ppo_learning.md "What the cores carry"):
#   python benchmarks/tables/memory_probe.py runs/cleancrit-*-v5__ppo_vanilla_baseline__* \
#       runs/cleancrit-*-v5__ppo_vanilla_baseline_nomem__*
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${2:-1-3}
STEPS=${STEPS:-1000000}
RUNS=${RUNS_DIR:-runs}  # another folder for shorter probes, so they never mix with the 1M runs
mkdir -p "$RUNS"
FULL=${ENVS:-"HalfCheetah-v5 Hopper-v5 Walker2d-v5 Ant-v5 InvertedDoublePendulum-v5"}  # ENVS="..." for a subset
MASKED="cleancrit/HalfCheetah-P-v5 cleancrit/Hopper-P-v5 cleancrit/Walker2d-P-v5 cleancrit/HalfCheetah-V-v5"

seed_list() { python -c "import sys; from cleancrit.sweep import parse_seeds; print(*parse_seeds(sys.argv[1]))" "$SEEDS"; }

sweep() {  # sweep SUFFIX ENVS... [-- flags]
  local suffix=$1; shift
  python -m cleancrit.sweep --algos ppo --variants vanilla --seeds "$SEEDS" --total-timesteps "$STEPS" \
    --workers "${WORKERS:-2}" --threads-per-run 1 --runs-dir "$RUNS" --exp-suffix "$suffix" --env-ids "$@"
}

case ${1:-} in
  full) sweep _baseline $FULL ;;
  variant) suffix=$3; shift 3; sweep "_baseline$suffix" $FULL -- "$@" ;;
  pairs) suffix=$3; shift 3  # each seed's reference and recurrent run side by side: comparable wall times
    for seed in $(seed_list); do
      SEEDS=$seed WORKERS=1 sweep "_baseline$suffix" $FULL -- "$@" &
      bash "$0" reference "$seed" &
      wait
    done ;;
  masked) sweep _baseline ${ENVS:-$MASKED}
          sweep _baseline_nomem ${ENVS:-$MASKED} -- --no-memory ;;
  reference)
    seeds=$(seed_list)
    for env in $FULL; do for seed in $seeds; do echo "$env $seed"; done; done | xargs -P 2 -L 1 bash -c 'ls -d '"$RUNS"'/${0//\//-}__ppo_mlp_reference__$1__*/done.json > /dev/null 2>&1 || \
      OMP_NUM_THREADS=1 python benchmarks/learning/ppo_mlp_reference.py --env-id "$0" --seed "$1" --total-timesteps '"$STEPS"' --runs-dir '"$RUNS"' \
      > "'"$RUNS"'/reference_${0//\//-}_$1.log" 2>&1' ;;
  *) echo "usage: $0 full|reference|masked [SEEDS] | variant|pairs SEEDS SUFFIX FLAGS..." >&2; exit 2 ;;
esac
