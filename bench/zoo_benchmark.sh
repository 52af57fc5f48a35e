#!/usr/bin/env bash
# The zoo table on the evaluation set (zoo_results/compare-eval.md/.csv and report.html): every learner trains with
# `agc-zoo train` on the training segments only (--synthetic 0) and is scored by `agc-zoo compare` with its policy
# alone on the evaluation segments, which no learner sees; the planners are evaluated once, into JSON that compare
# and report reuse.
#
#   bash bench/zoo_benchmark.sh TRAIN EVAL [SEED]        # e.g. ../shared/data/train ../shared/data/eval 0
#
# Budgets are in training model rows, the search's included: every baseline gets ROWS (default 1851920, what the
# quickstart AlphaGoControl spent) through --max-model-rows, and with LADDER=1 a second row at ten times that
# (models/<Algo>/residual-10x/). A row whose model is already in zoo_results/models/ is not trained again, and the
# planner's JSON-lines file resumes, so the script can be rerun after an interruption; the table's rows say what each
# cost. A row that a machine without lasting files trains in stages keeps its last stage's final model in
# models/<name>/in-progress/ (out of the table); the script continues that model (-i: fresh episodes and, for SAC and
# TD3, an empty replay buffer) and removes it once the row is done. Runs two at a time fit this 2-core machine with
# AGC_THREADS=1.
set -euo pipefail
train_data=$(cd "$1" && pwd)
eval_data=$(cd "$2" && pwd)
seed=${3:-0}
rows=${ROWS:-1851920}
cd "$(dirname "$0")/.."
logs=${ZOO_LOGS:-logs/zoo_benchmark}
out=zoo_results
models=$out/models
common=(--seed "$seed" --data "$train_data" --synthetic 0 --eval-data "$eval_data")

train() {  # destination algo [options...]
  local name=$1 algo=$2
  shift 2
  local dest=$models/$name
  if [ -f "$dest/TinyPhysics-v0.zip" ]; then return; fi
  local folder=$logs/$name resume=()
  if [ -f "$dest/in-progress/TinyPhysics-v0.zip" ]; then resume=(-i "$dest/in-progress/TinyPhysics-v0.zip"); fi
  rm -rf "$folder"
  agc-zoo train "$algo" "${common[@]}" -f "$folder" "${resume[@]}" "$@"
  local run
  run=$(ls -d "$folder"/*/TinyPhysics-v0_1)
  mkdir -p "$dest"
  cp -r "$run/TinyPhysics-v0.zip" "$run/TinyPhysics-v0" "$run/evaluations.npz" "$run/model_rows.npz" "$dest/"
  rm -rf "$dest/in-progress"
}

train AlphaGoControl agc
train AlphaGoControl/full agc -c AlphaGoControl-full --save-freq 1600
zips=("$models/AlphaGoControl/TinyPhysics-v0.zip" "$models/AlphaGoControl/full/TinyPhysics-v0.zip")
for algo in PPO SAC TD3; do
  # -n is a ceiling: the row budget ends each run
  train "$algo" "$algo" -n 100000000 --max-model-rows "$rows"
  train "$algo/residual" "$algo" -c "$algo-residual" -n 100000000 --max-model-rows "$rows"
  zips+=("$models/$algo/TinyPhysics-v0.zip" "$models/$algo/residual/TinyPhysics-v0.zip")
  if [ "${LADDER:-0}" = 1 ]; then
    train "$algo/residual-10x" "$algo" -c "$algo-residual" -n 1000000000 --max-model-rows $((10 * rows))
    zips+=("$models/$algo/residual-10x/TinyPhysics-v0.zip")
  fi
done
# AlphaZeroControl, and the paper's two ablations of its guided search (AlphaGoControl-paper with one part taken away;
# the quickstart's plans need the PID's proposals and its closed loop), at the same rows
train AlphaZeroControl/train a0c -n 100000000 --max-model-rows "$rows"
zips+=("$models/AlphaZeroControl/train/TinyPhysics-v0.zip")
for ablation in "no-sampling prior:uniform" "no-rollouts rollout:random guided_tree:False"; do
  read -r name params <<<"$ablation"
  # shellcheck disable=SC2086  # the params are separate words
  train "AlphaGoControl/ablation-$name-train" agc -c AlphaGoControl-paper -n 100000000 --max-model-rows "$rows" -params $params
  zips+=("$models/AlphaGoControl/ablation-$name-train/TinyPhysics-v0.zip")
done
for name in AlphaZeroControl AlphaGoControl/ablation-no-sampling AlphaGoControl/ablation-no-rollouts PPO/synthetic SAC/synthetic; do
  if [ -f "$models/$name/TinyPhysics-v0.zip" ]; then zips+=("$models/$name/TinyPhysics-v0.zip"); fi  # synthetic-trained
done

planners=()
# versioned preset names, so that each file says what it holds (the default, guided-mcts, is v8 since session 25; v7 the
# default before it; v5 the AlphaGoControl rows' teacher); each call resumes its file (a finished one is only read back)
# and refuses a file that holds another preset's settings
for preset in ${PLANNERS:-guided-mcts-v8 guided-mcts-v7 guided-mcts-v5}; do
  json=$out/planning-eval/$preset.json
  agc-zoo eval "$preset" --data "$eval_data" --batch-size 10 --jsonl "$out/planning-eval/$preset.jsonl" --resume --json "$json"
  planners+=("$json")
done

# The committed models and planner files from before session 33 name no machine: they all ran on the 2-core machine
# that zoo_results/README.md describes. Anything this script trains or evaluates records its own.
unrecorded=${UNRECORDED_MACHINE:-x86_64, 2 CPUs, no GPU}
agc-zoo compare pid zero "${planners[@]}" "${zips[@]}" --data "$eval_data" --machine "$unrecorded" --out "$out/compare-eval"
agc-zoo report pid zero "${planners[@]}" "${zips[@]}" --data "$eval_data" --machine "$unrecorded" --out "$out/report.html"
