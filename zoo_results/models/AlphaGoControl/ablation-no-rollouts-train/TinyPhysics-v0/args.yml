algo: AlphaGoControl
conf_file: AlphaGoControl-paper
data: ../shared/data/train
eval_data: ../shared/data/eval
eval_segs: 100
max_model_rows: 1851920
model_rows: 1853080
n_timesteps: 10000000
params:
- rollout:random
- guided_tree:False
save_freq: null
seed: 0
stopped_at_budget: true
synthetic: 0
total_timesteps: 59000
trained_agent: null
wall_s: 2640.8629643510067
