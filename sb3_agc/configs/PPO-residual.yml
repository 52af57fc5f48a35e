# rl-zoo3 format. PPO with the PID head start (`agc-zoo train PPO -c PPO-residual`): the actor is the PID plus a
# zero-initialised residual with a small initial spread (log std -3, about 0.05 in steer), so the untrained policy
# plays the PID; rewards are normalised (VecNormalize), observations not, since the residual reads the PID off them.
# learning_rate, gamma, gae_lambda, n_epochs and clip_range are the best of a short Optuna search on training segments
# only (zoo_results/tuning/PPO-residual/: `agc-zoo tune PPO -c PPO-residual --data ../shared/data/train --n-trials 8
# --max-model-rows 240000`, seed 0; 73.16 on train 00100-00115 against the PID's 75.74 there); before it they were
# the public PPO's gamma 0.95 and gae_lambda 0.9 and configs/PPO.yml's others (lr 3e-4, 10 epochs, clip 0.2).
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
  n_epochs: 5
  learning_rate: 0.000125
  gamma: 0.9
  gae_lambda: 0.95
  clip_range: 0.3
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
