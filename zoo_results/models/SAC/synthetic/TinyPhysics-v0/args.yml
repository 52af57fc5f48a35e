algo: SAC
conf_file: null
data: null
eval_segs: 12
interrupted_at: 1105168
n_timesteps: 1505360
params:
- gradient_steps:1
- train_freq:4
seed: 0
synthetic: 200
trained_agent: null
