# rl-zoo3 format. AlphaZeroControl: the same search and budget as AlphaGoControl's default, from scratch (policy
# prior at every level, value-network leaves, no PID anywhere).
TinyPhysics-v0:
  n_timesteps: 3000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)"
  n_envs: 1
  eval_freq: 1000
  n_workers: 10
  episode_steps: 100
  learning_rate: 0.001
  batch_size: 1000
  n_epochs: 10
  buffer_size: 100000
  mcts_depth: 3
  mcts_simulations: 10
  action_variance: 0.1
  exploration_weight: 0.1
  widening_k: 2
  widening_alpha: 0.5
  dirichlet_alpha: 0.5
  temperature: 1.0
  gamma: 0.99
  ent_coef: 0.001
  vf_coef: 0.5
  l2_coef: 0.0001
