# rl-zoo3 format. `agc-zoo train AlphaGoControl -c AlphaGoControl-full`: the long run whose model the zoo table
# reports (zoo_results/models/AlphaGoControl/full/). It is the quickstart (configs/AlphaGoControl.yml) run four times
# as long: the same collector and student, so its first 4,800 states are the quickstart's. 19,200 searched states are
# 7,407,440 model rows, 4,883 s of one core here beside other runs (about 14,000 searched states per hour); 45.81 on
# ../shared/data/eval, 0.540 of the PID (its checkpoints score 45.3-46.4 from 6,400 states on).
# bench/checkpoint_curve.py scores its checkpoints exactly for the learning curve.
# Resumable: run it with --save-freq 1600 and continue with -i on the newest checkpoint (its replay buffer is saved
# beside it).
TinyPhysics-v0:
  n_timesteps: 19200
  policy: ResidualPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[], vf=[256, 256]), activation_fn=nn.ReLU, log_std_init=-2)"
  n_envs: 1
  env_kwargs: {warmup_steers: true}
  eval_freq: 4800
  n_workers: 16
  episode_steps: 100
  learning_rate: 0.001
  batch_size: 256
  n_epochs: 20
  buffer_size: 100000
  mcts_depth: 3
  mcts_simulations: 32
  action_variance: 0.01
  exploration_weight: 0.1
  widening_k: 1
  widening_alpha: 1.0
  dirichlet_alpha: 0.5
  temperature: 0.3
  gamma: 0.99
  ent_coef: 0.0
  vf_coef: 0.5
  l2_coef: 0.0001
  actor_solve: true
  ridge: 1.0
  bc_steps: 0
  search_kwargs: {horizon: 9, hold: 5, wave: 8, transitions: expected, nearest_tokens: true, warmup_steers: true, warm_start: true, include_prior: true, expected_cost: true, choose: mean, plan: 10, knots: 4, recentre: true, sigma_decay: 0.5, gauss_newton: true, damping: 0.1, smooth_cost: 50.0, variance_cost: 20.0}
