# rl-zoo3 format. PPO on the batched VecEnv: 16 segments per model call; one rollout is one full episode (400 steps).
TinyPhysics-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)"
  n_envs: 16
  eval_freq: 40000
  n_steps: 400
  batch_size: 800
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
