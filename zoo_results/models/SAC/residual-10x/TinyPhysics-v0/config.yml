actor_warmup: 200000
batch_size: 256
buffer_size: 100000
eval_freq: 100000
gamma: 0.98
gradient_steps: 1
learning_rate: 2.78e-05
learning_starts: 0
n_envs: 16
n_timesteps: 30000000
normalize: dict(norm_obs=False, norm_reward=True)
pid_anchor: 2.5
policy: ResidualPolicy
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3)
tau: 0.001
train_freq: 1
