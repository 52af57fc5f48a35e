# rl-zoo3 format. PPO on the batched VecEnv: 16 segments per model call; one rollout is one full episode (400 steps).
# Observations and rewards are normalised (VecNormalize, as rl-zoo3 does; a checkpoint carries its statistics, so
# a run resumes exactly mid-episode). learning_rate, gamma,
# gae_lambda, n_epochs and clip_range are the best of a short Optuna search on training segments only (zoo_results/tuning/PPO/:
# `agc-zoo tune PPO -c PPO --data ../shared/data/train --n-trials 8 --max-model-rows 240000 -params normalize:True`,
# seed 0; 355.5 on train 00100-00115, where the PID scores 75.74: from scratch, 240,000 rows are far too few); before it
# they were SB3's defaults (lr 3e-4, gamma 0.99, lambda 0.95, 10 epochs, clip 0.2), without normalisation.
# Budget: about 1.2 model rows per env step; `--max-model-rows N` with a larger -n gives it another row's budget exactly.
TinyPhysics-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  normalize: true
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)"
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
