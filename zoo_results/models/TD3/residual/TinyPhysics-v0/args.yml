algo: TD3
conf_file: TD3-residual
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
interrupted_at: 1103616
max_model_rows: 1851920
model_rows: 1325056
n_timesteps: 1540000
params:
- pid_anchor:2.5
save_freq: 200000
seed: 0
synthetic: 0
total_timesteps: 1103616
trained_agent: null
wall_s: 3477.483459700001
