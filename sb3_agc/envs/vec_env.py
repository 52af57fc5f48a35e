"""A batched SB3 VecEnv: N segments stepped together with one model call per step."""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from sb3_agc.envs.env import spaces
from sb3_agc.envs.pool import SegmentPool, load_model
from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.model import PhysicsModel


class TinyPhysicsVecEnv(VecEnv):
    """``n_envs`` copies of ``TinyPhysics-v0`` in lockstep. Every episode has the same length, so all environments
    finish together and are reset together on fresh segments (the last observation goes to
    ``infos[i]["terminal_observation"]``, as SB3 expects).

    :param n_envs: number of segments simulated at once
    :param data: see :class:`~sb3_agc.envs.env.TinyPhysicsEnv`
    :param model: see :class:`~sb3_agc.envs.env.TinyPhysicsEnv`
    :param num_segs: see :class:`~sb3_agc.envs.env.TinyPhysicsEnv`
    :param seed: seed of the segment sampler
    :param segments: the segments to sample from (CSV paths or built-in segments), in place of ``data``/``num_segs``
    :param warmup_steers: see :class:`~sb3_agc.envs.env.TinyPhysicsEnv`
    """

    render_mode = None

    def __init__(
        self,
        n_envs: int,
        data: str | Path | None = None,
        model: str | Path | PhysicsModel | None = None,
        num_segs: int | None = None,
        seed: int | None = None,
        segments: list | None = None,
        warmup_steers: bool = False,
    ):
        observation_space, action_space = spaces()
        super().__init__(n_envs, observation_space, action_space)
        self.model = load_model(model)
        self.warmup_steers = warmup_steers
        self.pool = SegmentPool(segments) if segments is not None else SegmentPool.resolve(data, num_segs=num_segs)
        self.rng = np.random.default_rng(seed)
        self.task: ControlTask | None = None
        self.actions: np.ndarray | None = None
        self.episode: tuple[dict, list[np.ndarray]] | None = None  # the sampler's state at the episode's start, its actions

    def seed(self, seed: int | None = None) -> Sequence[None]:
        self.rng = np.random.default_rng(seed)
        return [None] * self.num_envs

    def _start(self) -> np.ndarray:
        self.episode = (self.rng.bit_generator.state, [])
        self.task = ControlTask.start(self.model, self.pool.sample(self.rng, self.num_envs), warmup_steers=self.warmup_steers)
        return self.task.observe()

    def snapshot(self) -> dict:
        """What :meth:`restore` needs to put this env back where it is, mid-episode: the segment sampler's state when
        the episode began and the actions played since (a few KB, where the simulator's histories are MB)."""
        if self.episode is None:
            return {"rng": self.rng.bit_generator.state, "actions": None}
        return {"rng": self.episode[0], "actions": np.array(self.episode[1])}

    def restore(self, snapshot: dict) -> None:
        """Replay a :meth:`snapshot`: the same segments, stepped with the same actions (the simulator is exact, so
        the state is the one saved; the replayed rows count on this env's model)."""
        self.rng.bit_generator.state = snapshot["rng"]
        self.task, self.episode = None, None
        if snapshot["actions"] is not None:
            self._start()
            for action in snapshot["actions"]:
                self.step_async(action)
                self.step_wait()

    def observe(self) -> np.ndarray:
        """The current observation of each environment."""
        return self.task.observe()

    def reset(self) -> np.ndarray:
        return self._start()

    def step_async(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        self.episode[1].append(self.actions)
        rewards = self.task.step(self.actions).astype(np.float32)
        done = self.task.done
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        obs = self.task.observe()
        if done:
            costs = self.task.sim.costs()
            for i, info in enumerate(infos):
                info["terminal_observation"] = obs[i]
                info["cost"] = {k: float(v[i]) for k, v in costs.items()}
            obs = self._start()
        return obs, rewards, np.full(self.num_envs, done), infos

    def expert_action(self) -> np.ndarray:
        """The PID prior's action for each environment, shaped ``[n_envs, 1]``."""
        return self.task.expert_action().astype(np.float32)[:, None]

    def close(self) -> None:
        self.task = None

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]
