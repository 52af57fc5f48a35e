algo: SAC
conf_file: SAC-residual
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
max_model_rows: 1851920
model_rows: 1848480
n_timesteps: 1540000
params:
- pid_anchor:2.5
save_freq: 200000
seed: 0
stopped_at_budget: false
synthetic: 0
total_timesteps: 1540000
trained_agent: null
wall_s: 6244.694782058999
