# The paper's Table 3 budget: 30 iterations of 100 workers x 200 steps (600k searched steps), depth 3, 10 simulations,
# action variance 0.1, tau 1. Hours on a 2-core machine: `agc-zoo train AlphaGoControl -c AlphaGoControl-paper`.
TinyPhysics-v0:
  n_timesteps: 600000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)"
  n_envs: 1
  eval_freq: 20000
  n_workers: 100
  episode_steps: 200
  learning_rate: 0.001
  batch_size: 10000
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
