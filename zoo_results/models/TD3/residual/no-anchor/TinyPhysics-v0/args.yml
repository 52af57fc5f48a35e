algo: TD3
conf_file: TD3-residual
data: /work/shared/data/train
eval_data: /work/shared/data/eval
eval_segs: 100
interrupted_at: 352608
max_model_rows: 1851920
model_rows: 424288
n_timesteps: 1540000
params:
- learning_rate:1e-5
save_freq: 200000
seed: 0
synthetic: 0
total_timesteps: 352608
trained_agent: null
wall_s: 1288.9382753010032
