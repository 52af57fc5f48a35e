batch_size: 800
clip_range: 0.2
ent_coef: 0.0
eval_freq: 40000
gae_lambda: 0.9
gamma: 0.95
learning_rate: 0.0003
max_grad_norm: 0.5
n_envs: 16
n_epochs: 10
n_steps: 400
n_timesteps: 3000000
normalize: dict(norm_obs=False, norm_reward=True)
policy: ResidualPolicy
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)
vf_coef: 0.5
