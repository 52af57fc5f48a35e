# rl-zoo3 format, keyed by env id. `agc-zoo train AlphaGoControl` uses this entry: about a quarter of an hour on a
# 2-core laptop (budgets count real control steps searched; each costs the search's model rows).
# configs/AlphaGoControl-paper.yml holds Table 3's full budget.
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
  mcts_simulations: 3
  action_variance: 0.0009
  exploration_weight: 0.1
  widening_k: 2
  widening_alpha: 0.5
  dirichlet_alpha: 0.5
  temperature: 0.05
  gamma: 0.99
  ent_coef: 0.001
  vf_coef: 0.5
  l2_coef: 0.0001
  bc_steps: 500
  search_kwargs: "dict(samples=16, hold=5, horizon=12, common_noise=True, include_prior=True, expected_cost=True)"
