# Tuned by: agc-zoo tune SAC -c SAC-residual --data ../shared/data/train --n-trials 8 --max-model-rows 480000 --out zoo_results/tuning/SAC-residual
# 8 finished trials (TPE, seed 0), each trained within 480,000 model rows
# on 284 training segments and scored on 16 held-back training segments; best: trial 5,
# total cost 80.85 there. Machine: x86_64, 2 cores.
TinyPhysics-v0:
  n_timesteps: 1540000
  policy: ResidualPolicy
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)
  normalize: dict(norm_obs=False, norm_reward=True)
  n_envs: 16
  eval_freq: 100000
  learning_rate: 2.7796258518939362e-05
  buffer_size: 100000
  learning_starts: 0
  batch_size: 256
  tau: 0.001
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  actor_warmup: 200000
  pid_anchor: 2.5
