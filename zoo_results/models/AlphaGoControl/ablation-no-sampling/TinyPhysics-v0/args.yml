algo: AlphaGoControl
conf_file: null
data: /work/shared/data/segments
eval_segs: 12
model_rows: 1505360
n_timesteps: 4800
params:
- prior:uniform
seed: 0
synthetic: 200
total_timesteps: 4800
trained_agent: null
wall_s: 1258.6321751720025
