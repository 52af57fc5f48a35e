# rl-zoo3 format. SAC with the PID head start (`agc-zoo train SAC -c SAC-residual`): the actor's pre-tanh mean is
# atanh(the PID's scaled action) plus a zero-initialised residual, its log std starts at -3 everywhere, so the untrained
# policy plays the PID; rewards are normalised (VecNormalize), observations not, since the residual reads the PID off
# them. learning_starts is 0: the buffer fills with the policy's (the PID's, with its small noise) actions rather than
# uniform random ones. actor_warmup holds the actor for the first 200,000 env steps while the critic learns from its
# transitions (TD3's head start left the PID at once without it). One gradient step per 16 env steps, which this
# machine affords at the quickstart's budget (1.85 M rows in 6,245 s and 7,885 s here, beside other runs).
# learning_rate, gamma and tau are the best of a short Optuna search on training segments only
# (zoo_results/tuning/SAC-residual/: `agc-zoo tune SAC -c SAC-residual --data ../shared/data/train --n-trials 8
# --max-model-rows 480000`, seed 0, sessions 16-19; trial 5, 80.85 on train
# 00100-00115 against the PID's 75.74 there: no trial got below the PID); before it they were lr 3e-4, gamma 0.99 and
# tau 0.005 (session 11's row, now models/SAC/residual/untuned/: 97.84 on the eval set); with these values the
# models/SAC/residual/ row (session 20) scores 92.76 there. The rest is configs/SAC.yml.
# pid_anchor 2.5 (TD3+BC's alpha, the PID as the behaviour) keeps the released actor near the PID: without it (session
# 10) the actor followed its critic's extrapolated gradient to the steer limits (5,140 and 95,448 on the eval set).
# Budget: about 1.2 model rows per env step, so the 1.54 M steps here are about the quickstart AlphaGoControl's
# 1.85 M rows (--max-model-rows 1851920 gives exactly those).
TinyPhysics-v0:
  n_timesteps: 1540000
  policy: ResidualPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)"
  normalize: "dict(norm_obs=False, norm_reward=True)"
  n_envs: 16
  eval_freq: 100000
  learning_rate: 2.78e-05
  buffer_size: 100000
  learning_starts: 0
  batch_size: 256
  tau: 0.001
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  actor_warmup: 200000
  pid_anchor: 2.5
