action_variance: 0.0025
batch_size: 256
bc_steps: 0
buffer_size: 100000
dirichlet_alpha: 0.5
ent_coef: 0.0
episode_steps: 400
eval_freq: 1600
exploration_weight: 0.1
gamma: 0.99
l2_coef: 0.0001
learning_rate: 0.001
mcts_depth: 3
mcts_simulations: 16
n_envs: 1
n_epochs: 20
n_timesteps: 4800
n_workers: 4
policy: ResidualPolicy
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-2)
search_kwargs: dict(horizon=17, hold=5, wave=16, transitions='expected', warm_start=True,
  include_prior=True, expected_cost=True)
temperature: 0.1
vf_coef: 0.5
widening_alpha: 1.0
widening_k: 1
