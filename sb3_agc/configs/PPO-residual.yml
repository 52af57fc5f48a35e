# rl-zoo3 format. PPO with the PID head start (`agc-zoo train PPO -c PPO-residual`): the actor is the PID plus a
# zero-initialised residual with a small initial spread (log std -3, about 0.05 in steer), so the untrained policy
# plays the PID; rewards are normalised (VecNormalize), observations not, since the residual reads the PID off them.
# gamma and gae_lambda are the public PPO's (0.95, 0.9); the rest is configs/PPO.yml, untuned.
# Budget: about 1.2 model rows per env step (each 400-step episode also simulates its 80 warm-up steps), so 200,000
# steps are about 240,000 rows; `--max-model-rows N` with a larger -n gives it another row's budget exactly.
# `-params bc_epochs:5` would also clone the PID first (see sb3_agc/zoo/baselines.py); the residual starts there anyway.
TinyPhysics-v0:
  n_timesteps: 200000
  policy: ResidualPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)"
  normalize: "dict(norm_obs=False, norm_reward=True)"
  n_envs: 16
  eval_freq: 40000
  n_steps: 400
  batch_size: 800
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
