algo: SAC
conf_file: SAC-residual
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
interrupted_at: 558400
max_model_rows: 1851920
model_rows: 671040
n_timesteps: 1540000
params:
- learning_rate:1e-5
save_freq: 200000
seed: 0
synthetic: 0
total_timesteps: 558400
trained_agent: null
wall_s: 2124.7330444500003
