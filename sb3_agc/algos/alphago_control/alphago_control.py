"""AlphaGoControl: guided MCTS collects the data, an SB3 ActorCriticPolicy distils it (the paper's section 4)."""

from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import safe_mean

from sb3_agc.algos.alphago_control.collector import ReplayBuffer, policy_mean, policy_value, search_episode
from sb3_agc.algos.alphago_control.policies import ResidualPolicy, solve_head
from sb3_agc.algos.alphago_control.ray_collector import RayCollector
from sb3_agc.algos.cloning import pid_rollouts
from sb3_agc.envs.features import PAST_LATACCEL
from sb3_agc.envs.pool import SegmentPool
from sb3_agc.envs.task import EPISODE_STEPS
from sb3_agc.errors import AGCError
from sb3_agc.search import GuidedMCTS, SearchConfig
from sb3_agc.sim.model import PhysicsModel

SelfAlphaGoControl = TypeVar("SelfAlphaGoControl", bound="AlphaGoControl")


def jitter_history(obs: th.Tensor, std: float) -> th.Tensor:
    """``obs`` with N(0, std^2) noise on its past lateral accelerations (``PAST_LATACCEL``), so that the student does
    not lean on a history as clean as the search's states were."""
    noisy = obs.clone()
    noisy[:, PAST_LATACCEL] += std * th.randn_like(noisy[:, PAST_LATACCEL])
    return noisy


class AlphaGoControl(BaseAlgorithm):
    """Expert-guided search distilled into a policy (AlphaGo Control, Table 3 defaults).

    Each iteration searches ``n_workers`` segments for ``episode_steps`` control steps with guided MCTS (Gaussian
    proposals around the prior, PID rollouts below the root), stores (observation, root actions, softmax(Q / tau),
    root value) in a replay buffer, and trains the policy for ``n_epochs`` on

        - sum_i pi_MCTS(a_i | s) log pi_theta(a_i | s) + vf_coef (V(s) - z)^2 - ent_coef H + l2_coef |theta|^2.

    Q is minus the discounted cost ahead, in the official total cost's units (each step's share of it), so the
    temperature tau is in cost units too: two root children whose Q differ by tau get target weights a factor e apart.

    With ``policy_play`` > 0 the collection is DAgger-style: from the second iteration on, that share of each
    iteration's segments plays the current policy's mean action while the search still labels every state, so the
    student learns from the states it reaches itself, not only from the search's. ``feature_noise`` adds Gaussian
    noise to the past lateral accelerations of the training observations, its std annealed linearly to a tenth of
    ``feature_noise`` over the run. With ``warmup_steers`` the policy's observations show estimated warm-up steers
    where they show 0 otherwise (:func:`~sb3_agc.envs.task.warmup_estimates`, read off what the first control step
    shows): the search's branches hold such estimates in the model's context (its ``warmup_steers`` setting), and
    its first actions follow them. By default the learner takes the setting of the env it is given (the env option
    of that name, rl-zoo3's ``env_kwargs``); it is saved with the model, and every controller that plays it
    (``agc-zoo eval`` and ``export``) builds the same observations.

    With ``actor_solve``, each iteration's gradient steps are followed by a closed-form solve of the actor's last
    linear layer and log std on the whole buffer (:func:`~sb3_agc.algos.alphago_control.policies.solve_head`): the
    exact minimiser of the same cross-entropy, with ``ridge`` on the layer's standardised inputs. With a linear actor
    (``net_arch=dict(pi=[], ...)``) that is the whole actor, which Adam alone does not settle in a few hundred steps.

    The search prior starts as the PID (the human prior); with ``prior_handover`` > 0 the proposals' centre moves to
    the policy's mean from that iteration on (the rollouts below the root stay as configured, except in a plan search,
    ``search_kwargs`` with ``plan`` > 0, whose plans are offsets from the prior's closed loop: there the rollouts that
    followed the prior's law follow the policy too). ``bc_steps``
    optionally warm-starts the actor by behaviour cloning of the PID, so that a handed-over prior starts near it.
    ``search_kwargs`` passes any further :class:`~sb3_agc.search.SearchConfig` field (horizon, hold, samples, ...).

    :param policy: ``"MlpPolicy"``, ``"ResidualPolicy"`` (the PID plus a learned, zero-initialised residual; see
        :mod:`~sb3_agc.algos.alphago_control.policies`) or an ActorCriticPolicy class
    :param env: a ``TinyPhysics-v0`` env or a ``TinyPhysicsVecEnv``; the search reads its model and segments
    :param learning_rate: Adam learning rate
    :param batch_size: minibatch size
    :param n_epochs: passes over the buffer's worth of minibatches per iteration
    :param buffer_size: replay capacity in searched states
    :param n_workers: segments searched in lockstep per iteration
    :param episode_steps: control steps searched per segment and iteration (at most 400)
    :param mcts_depth: tree depth
    :param mcts_simulations: simulations per control step
    :param action_variance: sigma^2 of the proposals
    :param exploration_weight: PUCT constant
    :param widening_k: progressive widening k
    :param widening_alpha: progressive widening alpha
    :param dirichlet_alpha: root Dirichlet noise
    :param temperature: tau of the policy target
    :param gamma: discount
    :param ent_coef: entropy bonus
    :param vf_coef: value loss weight
    :param l2_coef: L2 penalty on the weights
    :param prior: ``pid`` (AlphaGo style), ``policy`` or ``uniform`` proposals
    :param rollout: ``pid`` (guided rollouts), ``random``, ``policy`` or ``value``
    :param guided_tree: only the root widens; levels below it play the rollout policy
    :param prior_handover: the iteration from which the policy's mean is the proposals' centre (0: never)
    :param bc_steps: gradient steps of PID behaviour cloning before the first iteration
    :param policy_play: the share of each iteration's segments (from the second iteration) that play the policy
        while the search labels their states (DAgger); 0: the search plays every segment
    :param feature_noise: the std of the noise on the past lateral accelerations in training (m/s^2), at the start
    :param warmup_steers: the observations' warm-up steer slots hold estimates instead of 0 (None: as the env's do,
        or not without an env; a setting that differs from the env's is refused)
    :param actor_solve: solve the actor's last layer in closed form after each iteration's gradient steps
    :param ridge: with ``actor_solve``, the ridge penalty on the layer's standardised inputs (summed squared errors' units)
    :param search_kwargs: further search settings
    :param ray_actors: search on this many Ray actors (the ``[ray]`` extra), ``n_workers`` segments each per
        iteration, instead of in this process (0); the same seed and actor count give the same weights
    :param ray_address: with ``ray_actors``, the cluster (default: ``RAY_ADDRESS``, else a new local one)
    :param policy_kwargs: policy arguments (default ``net_arch=[256, 256]``, ReLU, ``log_std_init=-2``)
    :param tensorboard_log: TensorBoard folder
    :param verbose: 0 silent, 1 training info
    :param seed: seed of torch, numpy and the search
    :param device: torch device
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": ActorCriticPolicy, "ResidualPolicy": ResidualPolicy}
    policy: ActorCriticPolicy
    execution: ClassVar[tuple[str, ...]] = ("ray_actors", "ray_address")  # where it runs: not saved, not learnt

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 1e-3,
        batch_size: int = 10_000,
        n_epochs: int = 10,
        buffer_size: int = 100_000,
        n_workers: int = 100,
        episode_steps: int = 200,
        mcts_depth: int = 3,
        mcts_simulations: int = 10,
        action_variance: float = 0.1,
        exploration_weight: float = 0.1,
        widening_k: float = 2.0,
        widening_alpha: float = 0.5,
        dirichlet_alpha: float = 0.5,
        temperature: float = 1.0,
        gamma: float = 0.99,
        ent_coef: float = 0.001,
        vf_coef: float = 0.5,
        l2_coef: float = 1e-4,
        prior: str = "pid",
        rollout: str = "pid",
        guided_tree: bool = True,
        prior_handover: int = 0,
        bc_steps: int = 0,
        policy_play: float = 0.0,
        feature_noise: float = 0.0,
        warmup_steers: bool | None = None,
        actor_solve: bool = False,
        ridge: float = 1.0,
        search_kwargs: dict[str, Any] | None = None,
        ray_actors: int = 0,
        ray_address: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "cpu",
        _init_setup_model: bool = True,
    ):
        counts = {"batch_size": batch_size, "buffer_size": buffer_size, "n_workers": n_workers, "episode_steps": episode_steps}
        amounts = {"n_epochs": n_epochs, "bc_steps": bc_steps, "prior_handover": prior_handover, "ent_coef": ent_coef}
        amounts |= {"vf_coef": vf_coef, "l2_coef": l2_coef, "ray_actors": ray_actors, "feature_noise": feature_noise}
        amounts |= {"ridge": ridge}
        if not 0 <= policy_play <= 1:
            raise ValueError(f"policy_play must be in [0, 1], not {policy_play!r}")
        for bound, values in ((1, counts), (0, amounts)):
            for name, value in values.items():
                if value < bound:
                    raise ValueError(f"{name} must be at least {bound}, not {value!r}")
        policy_kwargs = {"net_arch": [256, 256], "activation_fn": th.nn.ReLU, "log_std_init": -2.0, **(policy_kwargs or {})}
        super().__init__(
            policy,
            env,
            learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box,),
        )
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.buffer_size = buffer_size
        self.n_workers = n_workers
        self.episode_steps = min(episode_steps, EPISODE_STEPS)
        self.mcts_depth = mcts_depth
        self.mcts_simulations = mcts_simulations
        self.action_variance = action_variance
        self.exploration_weight = exploration_weight
        self.widening_k = widening_k
        self.widening_alpha = widening_alpha
        self.dirichlet_alpha = dirichlet_alpha
        self.temperature = temperature
        self.gamma = gamma
        self.ent_coef = ent_coef
        self.vf_coef = vf_coef
        self.l2_coef = l2_coef
        self.prior = prior
        self.rollout = rollout
        self.guided_tree = guided_tree
        self.prior_handover = prior_handover
        self.bc_steps = bc_steps
        self.policy_play = policy_play
        self.feature_noise = feature_noise
        shown = self._env_shows_warmup_steers()
        if warmup_steers is not None and shown is not None and warmup_steers != shown:
            raise ValueError(f"warmup_steers={warmup_steers} but the env's observations have warmup_steers={shown}")
        self.warmup_steers = bool(shown if warmup_steers is None else warmup_steers)
        self.actor_solve = actor_solve
        self.ridge = ridge
        self.search_kwargs = dict(search_kwargs or {})
        self.ray_actors = ray_actors
        self.ray_address = ray_address
        self.iterations = 0
        self.model_rows = 0  # simulator rows spent on training, the search's included
        self.search_config()  # check the settings now, not at the first learn()
        if _init_setup_model:
            self._setup_model()

    def _env_shows_warmup_steers(self) -> bool | None:
        """The env's ``warmup_steers`` observation option, or None without a TinyPhysics env."""
        try:
            return None if self.env is None else bool(self.env.get_attr("warmup_steers")[0])
        except AttributeError:
            return None

    def search_config(self) -> SearchConfig:
        """The search settings implied by the hyperparameters (and the prior handed over so far)."""
        handed = bool(self.prior_handover) and self.iterations >= self.prior_handover
        planned = self.search_kwargs.get("plan", 0) > 0
        settings = {
            "simulations": self.mcts_simulations,
            "depth": self.mcts_depth,
            "sigma": float(np.sqrt(self.action_variance)),
            "exploration": self.exploration_weight,
            "widening_k": self.widening_k,
            "widening_alpha": self.widening_alpha,
            "dirichlet_alpha": self.dirichlet_alpha,
            "temperature": self.temperature,
            "gamma": self.gamma,
            "prior": "policy" if handed else self.prior,
            "rollout": "policy" if handed and planned and self.rollout == self.prior else self.rollout,
            "guided_tree": self.guided_tree,
            "seed": 0 if self.seed is None else self.seed,
            **self.search_kwargs,
        }
        return SearchConfig().replace(**settings)

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs)
        self.policy = self.policy.to(self.device)
        self.rng = np.random.default_rng(self.seed)
        self.replay_buffer: ReplayBuffer | None = None
        self._search: GuidedMCTS | None = None
        self._ray: RayCollector | None = None

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer"], []  # Adam's moments too, so that a continued run trains on as one would

    def set_parameters(self, load_path_or_dict, exact_match: bool = True, device: th.device | str = "auto") -> None:
        """SB3's, except that a model saved without its optimizer's state (before sb3-agc saved it) loads with the
        fresh optimizer it was saved with in effect."""
        if isinstance(load_path_or_dict, dict) and "policy.optimizer" not in load_path_or_dict:
            load_path_or_dict = {**load_path_or_dict, "policy.optimizer": self.policy.optimizer.state_dict()}
        super().set_parameters(load_path_or_dict, exact_match, device)

    def _excluded_save_params(self) -> list[str]:
        # SB3's list has replay_buffer; where the search runs is the run's choice, not the model's (see execution)
        return [*super()._excluded_save_params(), "rng", "_search", "_ray", *self.execution]

    def save_replay_buffer(self, path: str | Path) -> None:
        """Pickle the buffer of searched states, as SB3's off-policy learners save theirs (for checkpoints).

        :param path: the ``.pkl`` file
        """
        save_to_pkl(path, self.replay_buffer, self.verbose)

    def load_replay_buffer(self, path: str | Path) -> None:
        """Load a buffer that :meth:`save_replay_buffer` wrote.

        :param path: the ``.pkl`` file
        """
        self.replay_buffer = load_from_pkl(path, self.verbose)

    # The policy as plain numpy functions, for the search.
    def policy_mean(self, obs: np.ndarray) -> np.ndarray:
        return policy_mean(self.policy, obs)

    def policy_value(self, obs: np.ndarray) -> np.ndarray:
        return policy_value(self.policy, obs)

    def _sources(self) -> tuple[PhysicsModel, SegmentPool]:
        if self.env is None:
            raise AGCError("AlphaGoControl needs a TinyPhysics env to learn: pass env= or call set_env()")
        try:
            model, pool, shows = (self.env.get_attr(name)[0] for name in ("model", "pool", "warmup_steers"))
        except AttributeError:
            raise AGCError(
                "AlphaGoControl learns on TinyPhysics-v0 or TinyPhysicsVecEnv, whose simulator it searches"
            ) from None  # noqa: E501
        if shows != self.warmup_steers:
            raise AGCError(f"the env's warmup_steers is {shows}, the learner's {self.warmup_steers}: they must agree")
        return model, pool

    def _make_search(self) -> GuidedMCTS:
        config = self.search_config()
        return GuidedMCTS(config, policy=self.policy_mean, value=self.policy_value)

    def behaviour_clone(self, model: PhysicsModel, pool: SegmentPool, steps: int) -> float:
        """Fit the actor's mean to the PID on PID-driven states; returns the last loss."""
        rows_before = model.rows
        obs, expert = pid_rollouts(model, pool.sample(self.rng, self.n_workers), self.warmup_steers)
        self.model_rows += model.rows - rows_before
        x = th.as_tensor(obs, device=self.device)
        y = th.as_tensor(expert, dtype=th.float32, device=self.device)[:, None]
        loss = th.zeros(())
        for _ in range(max(1, steps)):
            rows = th.as_tensor(self.rng.integers(len(x), size=min(self.batch_size, len(x))), device=self.device)
            distribution = self.policy.get_distribution(x[rows])
            loss = th.nn.functional.mse_loss(distribution.distribution.mean, y[rows])
            self.policy.optimizer.zero_grad()
            loss.backward()
            self.policy.optimizer.step()
        return loss.item()

    def train(self) -> None:
        """``n_epochs`` passes of minibatch updates on the replay buffer."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses: dict[str, list[float]] = {"policy_loss": [], "value_loss": [], "entropy": [], "l2": []}
        batches = max(1, len(self.replay_buffer) // self.batch_size)
        for _ in range(self.n_epochs * batches):
            batch = self.replay_buffer.sample(self.rng, self.batch_size)
            obs, actions, target, value = (
                th.as_tensor(getattr(batch, f), device=self.device) for f in ("obs", "actions", "target", "value")
            )
            if self.feature_noise:
                obs = jitter_history(obs, self.feature_noise * (0.1 + 0.9 * self._current_progress_remaining))
            distribution = self.policy.get_distribution(obs).distribution  # Normal over the one steer dimension
            log_prob = distribution.log_prob(actions)  # [n, M] by broadcasting the mean and std over the root actions
            policy_loss = -(target * log_prob).sum(dim=1).mean()
            value_loss = th.nn.functional.mse_loss(self.policy.predict_values(obs).flatten(), value)
            entropy = distribution.entropy().mean()
            l2 = sum((p**2).sum() for name, p in self.policy.named_parameters() if "weight" in name)
            loss = policy_loss + self.vf_coef * value_loss - self.ent_coef * entropy + self.l2_coef * l2
            self.policy.optimizer.zero_grad()
            loss.backward()
            self.policy.optimizer.step()
            for key, item in zip(losses, (policy_loss, value_loss, entropy, l2), strict=True):
                losses[key].append(item.item())
        self._n_updates += self.n_epochs * batches
        if self.actor_solve:
            data, n = self.replay_buffer.data, len(self.replay_buffer)
            states = (th.as_tensor(getattr(data, f)[:n], device=self.device) for f in ("obs", "actions", "target"))
            solve_head(self.policy, *states, self.ridge)
        for key, items in losses.items():
            self.logger.record(f"train/{key}", float(np.mean(items)))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())

    def learn(
        self: SelfAlphaGoControl,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "AlphaGoControl",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfAlphaGoControl:
        """Alternate search episodes and distillation until ``total_timesteps`` real control steps are searched."""
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        model, pool = self._sources()
        if self.replay_buffer is None:
            width = self.search_config().max_children
            self.replay_buffer = ReplayBuffer(self.buffer_size, self.observation_space.shape[0], width)
        callback.on_training_start(locals(), globals())
        if self.bc_steps and self.num_timesteps == 0:
            self.logger.record("train/bc_loss", self.behaviour_clone(model, pool, self.bc_steps))
        try:
            while self.num_timesteps < total_timesteps:
                if not self._collect(model, pool, callback, total_timesteps):
                    break
                self.iterations += 1
                self.train()
                if log_interval and self.iterations % log_interval == 0:
                    self._dump_logs()
        finally:
            if self._ray is not None:  # the actors go with the learn() call, leaving the cluster's CPUs free
                self._ray.shutdown()
                self._ray = None
        callback.on_training_end()
        return self

    def _collect(self, model: PhysicsModel, pool: SegmentPool, callback, total_timesteps: int) -> bool:
        """One iteration of search over fresh segments; False when a callback asks to stop."""
        callback.on_rollout_start()  # before the segments are drawn, so a checkpoint saved here resumes exactly
        rows_before = model.rows
        segments = pool.sample(self.rng, self.n_workers * max(1, self.ray_actors))
        steps = min(self.episode_steps, -(-(total_timesteps - self.num_timesteps) // len(segments)))  # the budget's end
        played = np.arange(len(segments)) < (round(self.policy_play * len(segments)) if self.iterations else 0)
        if self.ray_actors:
            collector = self._ray_collector(model)
            episode, spent = collector.episode(self.search_config(), self.policy, segments, steps, played, self.warmup_steers)
            model.count(**spent)  # the actors' rows count as the learner's model's, as its callbacks and budgets read it
        else:
            search = self._make_search()
            episode = search_episode(model, segments, search, steps, self.policy_mean, played, self.warmup_steers)
        returns = np.zeros(len(segments))
        for batch, rewards in episode:
            self.replay_buffer.add(batch)
            returns += rewards
            self.num_timesteps += len(segments)
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            callback.update_locals(locals())
            if not callback.on_step():
                self.model_rows += model.rows - rows_before
                return False
        self.model_rows += model.rows - rows_before
        self.ep_info_buffer.extend({"r": float(r), "l": self.episode_steps} for r in returns)
        callback.on_rollout_end()
        return True

    def _ray_collector(self, model: PhysicsModel) -> RayCollector:
        """The Ray actors, started at the first search on Ray and kept until ``learn()`` returns."""
        if self._ray is None:
            self._ray = RayCollector(model.path, self.ray_actors, self.ray_address, self.search_config())
        return self._ray

    def _dump_logs(self) -> None:
        self.logger.record("time/iterations", self.iterations, exclude="tensorboard")
        if self.ep_info_buffer:
            self.logger.record("rollout/search_return_mean", safe_mean([ep["r"] for ep in self.ep_info_buffer]))
        self.logger.record("rollout/model_rows", self.model_rows)
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)
