# rl-zoo3 format, keyed by env id. `agc-zoo train AlphaGoControl` uses this entry (the quickstart): 4,800 searched
# states, 1,851,920 model rows (380 per state), 1,244 s of one core here beside another run here.
# The collector is the planner's measured default, the `guided-mcts` preset (v5), spelled out in search_kwargs and the
# mcts_* keys; each of the 3 iterations searches 16 fresh training segments for their first 100 control steps, so
# that the student sees 48 segments rather than 12 long ones.
# The actor is the PID plus a zero-initialised residual that is *linear* in the observation (pi=[]), trained on the
# mission's targets (cross-entropy to softmax(Q / tau) over the root actions) and, after each iteration's Adam steps,
# solved for them in closed form (actor_solve, ridge 1 on standardised features); the critic keeps its MLP. The
# search's action is nearly linear in the observation (a ridge fit of its residual over the PID explains 99.7% of its
# variance on 4,800 searched states); MLP actors and the Adam-only linear actor kept less of it
# (zoo_results/distillation.md). The observation shows estimated warm-up steers (env_kwargs: the env's warmup_steers
# option, which the learner follows), the estimates that the search's branches hold in the model's context: without
# them the student lost most of its teacher's lead in the first 20 control steps. Scored with the policy alone on
# ../shared/data/eval: 47.13, 0.555 of the PID's 84.85 (without warmup_steers 56.79, 0.669).
# configs/AlphaGoControl-paper.yml holds Table 3's full budget.
TinyPhysics-v0:
  n_timesteps: 4800
  policy: ResidualPolicy
  policy_kwargs: "dict(net_arch=dict(pi=[], vf=[256, 256]), activation_fn=nn.ReLU, log_std_init=-2)"
  n_envs: 1
  env_kwargs: {warmup_steers: true}
  eval_freq: 1600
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
