# Tuned by: agc-zoo tune PPO -c PPO --data /work/shared/data/train --n-trials 8 --max-model-rows 240000 --out /work/runs/tune-ppo-plain -params normalize:True
# 8 finished trials (TPE, seed 0), each trained within 240,000 model rows
# on 284 training segments and scored on 16 held-back training segments; best: trial 0,
# total cost 355.53 there. Machine: x86_64, 2 cores.
TinyPhysics-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)
  n_envs: 16
  eval_freq: 40000
  n_steps: 400
  batch_size: 800
  n_epochs: 5
  learning_rate: 0.00012520653814999459
  gamma: 0.9
  gae_lambda: 0.95
  clip_range: 0.3
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: true
