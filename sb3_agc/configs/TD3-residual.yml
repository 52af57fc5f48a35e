# rl-zoo3 format. TD3 with the PID head start (`agc-zoo train TD3 -c TD3-residual`): the actor is tanh(atanh(the PID's
# scaled action) plus a zero-initialised residual), so the untrained policy plays the PID; exploration is Gaussian
# action noise of 0.05 in the scaled action (0.1 in steer), rl-zoo3's noise_type/noise_std; rewards are normalised
# (VecNormalize), observations not, since the residual reads the PID off them. learning_starts is 0: the buffer fills
# with the noisy PID's actions rather than uniform random ones. actor_warmup holds the actor (the PID) for the first
# 200,000 env steps while the critic learns from its transitions: without it the actor followed an untrained critic
# and left the PID at once. One gradient step per 16 env steps, which this machine affords at the quickstart's budget
# (1.85 M rows in 4,768 s here, beside other runs). learning_rate, batch_size and tau are the best of a short Optuna
# search on training segments only (zoo_results/tuning/TD3-residual/: `agc-zoo tune TD3 -c TD3-residual --data
# ../shared/data/train --n-trials 8 --max-model-rows 480000`, seed 0, stopped at 6 finished trials;
# trial 7, 80.60 on train 00100-00115 against the PID's 75.74 there: no trial got below the PID); before it they were
# lr 3e-4, batch 256 and SB3's tau 0.005 (session 14's row, now models/TD3/residual/untuned/: 95.31 on the eval set).
# The rest is configs/TD3.yml.
# pid_anchor 2.5 (TD3+BC's alpha, the PID as the behaviour) keeps the released actor near the PID: without it (session
# 10) the actor followed its critic's extrapolated gradient to the steer limits (5,140 and 95,448 on the eval set).
# Budget: about 1.2 model rows per env step, so the 1.54 M steps here are about the quickstart AlphaGoControl's
# 1.85 M rows (--max-model-rows 1851920 gives exactly those).
TinyPhysics-v0:
  n_timesteps: 1540000
  policy: ResidualPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU)"
  normalize: "dict(norm_obs=False, norm_reward=True)"
  noise_type: normal
  noise_std: 0.05
  n_envs: 16
  eval_freq: 100000
  learning_rate: 1.42e-05
  buffer_size: 100000
  learning_starts: 0
  batch_size: 128
  tau: 0.02
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  actor_warmup: 200000
  pid_anchor: 2.5
