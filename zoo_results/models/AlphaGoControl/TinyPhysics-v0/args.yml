algo: AlphaGoControl
conf_file: null
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
max_model_rows: null
model_rows: 1851920
n_timesteps: 4800
params:
- warmup_steers:True
save_freq: 1600
seed: 0
stopped_at_budget: false
synthetic: 0
total_timesteps: 4800
trained_agent: null
wall_s: 1244.3010692609987
