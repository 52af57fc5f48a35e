#!/usr/bin/env bash
# The committed zoo benchmark (zoo_results/): every learner trained with `agc-zoo train` on the same simulator budget
# in model rows, on synthetic segments only, then evaluated with `agc-zoo compare` on the real segments of DATA,
# none of which any learner trained on. The planner's row is evaluated once, into guided-mcts.json, which compare reuses.
#
#   bash bench/zoo_benchmark.sh DATA [ROWS] [SEED]
#
# ROWS (default 1505360, what AlphaGoControl's default config spends: 4800 searched steps at about 314 rows each) is
# the budget: PPO and SAC get ROWS env steps (about one model row each); the ablations are AlphaGoControl's config
# with one setting changed, so they spend the same rows; AlphaZeroControl gets A0C_STEPS env steps (default 51200,
# measured at 1,628,880 rows). Steps that a run already finished are skipped, so the script can be rerun.
set -euo pipefail
data=$(cd "$1" && pwd)
rows=${2:-1505360}
seed=${3:-0}
cd "$(dirname "$0")/.."
logs=${ZOO_LOGS:-logs/zoo_benchmark}
out=zoo_results
held=$(find "$data" -maxdepth 1 -name '*.csv' | wc -l)

train() {  # name algo steps [params...]
  local name=$1 algo=$2 steps=$3
  shift 3
  local dest=$out/models/$name
  if [ -f "$dest/TinyPhysics-v0.zip" ]; then return; fi
  local folder=$logs/$name
  rm -rf "$folder"
  agc-zoo train "$algo" -n "$steps" --seed "$seed" --data "$data" --eval-segs "$held" --log-folder "$folder" "$@"
  local run
  run=$(ls -d "$folder"/*/TinyPhysics-v0_1)
  mkdir -p "$dest"
  cp -r "$run/TinyPhysics-v0.zip" "$run/TinyPhysics-v0" "$run/evaluations.npz" "$run/model_rows.npz" "$dest/"
}

train AlphaGoControl agc 4800
train PPO ppo "$rows"
train SAC sac "$rows" -params gradient_steps:1 train_freq:4
train AlphaZeroControl a0c "${A0C_STEPS:-51200}"
train AlphaGoControl/ablation-no-sampling agc 4800 -params prior:uniform
train AlphaGoControl/ablation-no-rollouts agc 4800 -params rollout:random guided_tree:False

[ -f "$out/guided-mcts.json" ] || agc-zoo eval guided-mcts-v1 --data "$data" --json "$out/guided-mcts.json"

models=(AlphaGoControl AlphaZeroControl AlphaGoControl/ablation-no-sampling AlphaGoControl/ablation-no-rollouts PPO SAC)
zips=()
for m in "${models[@]}"; do zips+=("$out/models/$m/TinyPhysics-v0.zip"); done
agc-zoo compare pid "$out/guided-mcts.json" "${zips[@]}" --data "$data" --out "$out/compare"
agc-zoo plot curves "${zips[@]/%TinyPhysics-v0.zip/}" --out "$out/curves.png"
agc-zoo plot trajectories pid guided-mcts "$out/models/AlphaGoControl/TinyPhysics-v0.zip" "$out/models/PPO/TinyPhysics-v0.zip" \
  --data "$data" --segment 00000.csv --out "$out/trajectories.png"
