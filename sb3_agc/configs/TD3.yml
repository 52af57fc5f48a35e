# rl-zoo3 format. TD3 on the batched VecEnv (16 segments per model call).
TinyPhysics-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU)"
  n_envs: 16
  eval_freq: 20000
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.99
  train_freq: 1
  gradient_steps: 4
