#!/usr/bin/env bash
# Steps per second of every algorithm, in side-by-side pairs on the two cores (one thread each),
# so that both runs of a pair see the same machine (this host's speed drifts over minutes):
#   1. recurrent PPO (defaults: N = 512 actor core, mlp critic) | a feed-forward PPO
#      (benchmarks/learning/ppo_mlp_reference.py)
#   1t. PPO --critic-cell tanh (a recurrent critic) | the feed-forward PPO;   1c. PPO defaults | PPO --critic-cell tanh
#   2. PPO vanilla | PPO --crit-mode lyapunov (the global mode's cost); 2c. the same on CartPoleNoVel
#   3. PPO --crit | VPG --crit
#   4. VPG vanilla | DDPG --preset cpu
#   5. TD3 --preset cpu | SAC --preset cpu      6. the same with --crit
#   7. TD3 defaults | SAC defaults (N = 512; 200 updates after a 200-step warm-up)
#   8. DDPG defaults | DDPG defaults --crit
#   a. not a pair: PPO defaults, PPO --critic-cell tanh and the feed-forward PPO one at a time,
#      then again in the reverse order (each alone on the machine; only with PAIRS="a")
# Then the off-policy bound (benchmarks/speed/offpolicy_bound.py) and a table of charts/SPS and, for
# the off-policy runs, charts/SPS_learning (the rate while learning, without the warm-up).
# Usage: bash benchmarks/speed/throughput.sh [PPO/VPG steps, default 30720] [off-policy steps, default 10000]
#        PAIRS="1 2" bash benchmarks/speed/throughput.sh     # only those pairs (the bound runs with pair 8)
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-30720}; off=${2:-10000}
export OMP_NUM_THREADS=1 PYTHONPATH=$PWD  # this tree's code, wherever it is installed
out=runs/throughput_$(date +%s); mkdir -p "$out"
run() {  # run NAME SCRIPT FLAGS...: one run in $out, its log there too
  local name=$1 script=$2; shift 2
  (cd "$out" && python "$OLDPWD/$script" --threads 1 --no-save-model --checkpoint-every 0 --exp-name "$name" "$@" \
     > "$name.log" 2>&1) || echo "$name failed: $out/$name.log" >&2
}
reference() {  # reference LOG: the feed-forward PPO (seed 1) in $out, its log $out/LOG
  (cd "$out" && python "$OLDPWD/benchmarks/learning/ppo_mlp_reference.py" --seed 1 --total-timesteps "$steps" > "$1" 2>&1)
}
ppo=(algos/ppo_crit.py --total-timesteps "$steps"); vpg=(algos/vpg_crit.py --total-timesteps "$steps")
cpu=(--preset cpu --total-timesteps "$off" --eval-every 0)
big=(--total-timesteps "${BIG_STEPS:-400}" --learning-starts 200 --eval-every 0 --log-every 20)
pair() { [[ " ${PAIRS:-1 1t 1c 2 2c 3 4 5 6 7 8} " == *" $1 "* ]]; }  # PAIRS="1 2": only those pairs
if [[ " ${PAIRS:-} " == *" a "* ]]; then
  run ppo_vanilla_alone1 "${ppo[@]}"; run ppo_tanhcritic_alone1 "${ppo[@]}" --critic-cell tanh
  reference ppo_mlp_alone1.log; reference ppo_mlp_alone2.log
  run ppo_tanhcritic_alone2 "${ppo[@]}" --critic-cell tanh; run ppo_vanilla_alone2 "${ppo[@]}"
fi
if pair 1; then
  run ppo_vanilla "${ppo[@]}" & reference ppo_mlp.log; wait
fi
if pair 1t; then
  run ppo_tanhcritic "${ppo[@]}" --critic-cell tanh & reference ppo_mlp_1t.log; wait
fi
if pair 1c; then run ppo_vanilla_1c "${ppo[@]}" & run ppo_tanhcritic_1c "${ppo[@]}" --critic-cell tanh; wait; fi
if pair 2; then run ppo_vanilla_2 "${ppo[@]}" & run ppo_lyapunov "${ppo[@]}" --crit --crit-mode lyapunov; wait; fi
if pair 2c; then  # the same on CartPoleNoVel with the study's flags (four Lyapunov calls per update)
  cp=(--env-id cleancrit/CartPoleNoVel-v1 --update-epochs 4 --ent-coef 0.01)
  run ppo_vanilla_cp "${ppo[@]}" "${cp[@]}" & run ppo_lyapunov_cp "${ppo[@]}" "${cp[@]}" --crit --crit-mode lyapunov --reg-every 16
  wait
fi
if pair 3; then run ppo_crit "${ppo[@]}" --crit & run vpg_crit "${vpg[@]}" --crit; wait; fi
if pair 4; then run vpg_vanilla "${vpg[@]}" & run ddpg_cpu algos/ddpg_crit.py "${cpu[@]}"; wait; fi
if pair 5; then run td3_cpu algos/td3_crit.py "${cpu[@]}" & run sac_cpu algos/sac_crit.py "${cpu[@]}"; wait; fi
if pair 6; then
  run td3_cpu_crit algos/td3_crit.py "${cpu[@]}" --crit & run sac_cpu_crit algos/sac_crit.py "${cpu[@]}" --crit; wait
fi
if pair 7; then run td3_default algos/td3_crit.py "${big[@]}" & run sac_default algos/sac_crit.py "${big[@]}"; wait; fi
if pair 8; then
  run ddpg_default algos/ddpg_crit.py "${big[@]}" & run ddpg_default_crit algos/ddpg_crit.py "${big[@]}" --crit; wait
  python benchmarks/speed/offpolicy_bound.py
fi
python - "$out" <<'PY'
import glob, os, re, sys
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
print("\n| run | charts/SPS (last) | charts/SPS_learning (last) |\n|-|-|-|")
for d in sorted(glob.glob(f"{sys.argv[1]}/runs/*")):
    acc = EventAccumulator(d).Reload()
    tags = acc.Tags()["scalars"]
    last = lambda t: f"{acc.Scalars(t)[-1].value:.1f}" if t in tags else "-"
    print(f"| {os.path.basename(d).split('__')[1]} | {last('charts/SPS')} | {last('charts/SPS_learning')} |")
for log in sorted(glob.glob(f"{sys.argv[1]}/ppo_mlp.log") + glob.glob(f"{sys.argv[1]}/ppo_mlp_*.log")):
    sps = re.findall(r"SPS (\d+)", open(log).read())
    print(f"| ppo_mlp_reference{os.path.basename(log)[7:-4]} | {sps[-1] if sps else 'failed'} | - |")
PY
