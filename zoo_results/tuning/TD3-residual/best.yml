# Tuned by: agc-zoo tune TD3 -c TD3-residual --data ../shared/data/train --n-trials 8 --max-model-rows 480000 --out zoo_results/tuning/TD3-residual
# 6 finished trials (TPE, seed 0), each trained within 480,000 model rows
# on 284 training segments and scored on 16 held-back training segments; best: trial 7,
# total cost 80.60 there. Machine: x86_64, 2 cores.
TinyPhysics-v0:
  n_timesteps: 1540000
  policy: ResidualPolicy
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU)
  normalize: dict(norm_obs=False, norm_reward=True)
  noise_type: normal
  noise_std: 0.05
  n_envs: 16
  eval_freq: 100000
  learning_rate: 1.4210736239935741e-05
  buffer_size: 100000
  learning_starts: 0
  batch_size: 128
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  actor_warmup: 200000
  pid_anchor: 2.5
  tau: 0.02
