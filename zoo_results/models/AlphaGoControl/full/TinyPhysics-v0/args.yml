algo: AlphaGoControl
conf_file: AlphaGoControl-full
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
max_model_rows: null
model_rows: 7407440
n_timesteps: 19200
params:
- warmup_steers:True
save_freq: 1600
seed: 0
stopped_at_budget: false
synthetic: 0
total_timesteps: 19200
trained_agent: null
wall_s: 4883.424048572
