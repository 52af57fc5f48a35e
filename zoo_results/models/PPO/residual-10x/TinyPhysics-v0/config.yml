batch_size: 800
clip_range: 0.3
ent_coef: 0.0
eval_freq: 40000
gae_lambda: 0.95
gamma: 0.9
learning_rate: 0.000125
max_grad_norm: 0.5
n_envs: 16
n_epochs: 5
n_steps: 400
n_timesteps: 30000000
normalize: dict(norm_obs=False, norm_reward=True)
policy: ResidualPolicy
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)
vf_coef: 0.5
