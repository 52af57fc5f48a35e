# rl-zoo3 format. TD3 from scratch on the batched VecEnv (16 segments per model call): configs/TD3-residual.yml without
# the head start (an MLP actor, no actor_warmup, no pid_anchor), so the two rows differ only in it. Observations and
# rewards are normalised (VecNormalize, as rl-zoo3 does); the first 2,000 steps are uniform random actions (SB3's
# learning_starts), then Gaussian action noise of 0.05 in the scaled action (0.1 in steer). One gradient step per 16
# env steps, as the head-start row; untuned.
# Budget: about 1.2 model rows per env step, so the 1.54 M steps here are about the quickstart AlphaGoControl's
# 1.85 M rows (--max-model-rows 1851920 gives exactly those).
TinyPhysics-v0:
  n_timesteps: 1540000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU)"
  normalize: true
  noise_type: normal
  noise_std: 0.05
  n_envs: 16
  eval_freq: 100000
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
