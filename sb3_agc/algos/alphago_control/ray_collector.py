"""The collector on Ray: each actor searches its own segments with its own model session and returns the episode's
distillation batches to the learner, which trains on them exactly as on locally searched ones."""

from functools import partial
from pathlib import Path

import numpy as np
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_agc.actors import cluster_gpus, connect, map_actors, start_actors, stop_actors
from sb3_agc.algos.alphago_control.collector import SearchBatch, policy_mean, policy_value, search_episode
from sb3_agc.search import GuidedMCTS, SearchConfig
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment

Episode = list[tuple[SearchBatch, np.ndarray]]  # one (distillation batch, rewards) per control step


def snapshot(policy: ActorCriticPolicy) -> dict:
    """What an actor needs to rebuild ``policy`` on its CPU: SB3's constructor parameters and the weights."""
    state = {k: v.detach().cpu() for k, v in policy.state_dict().items()}
    return {"class": type(policy), "data": policy._get_constructor_parameters(), "state": state}


def rebuild(policy: dict) -> ActorCriticPolicy:
    """The policy of a :func:`snapshot`."""
    net = policy["class"](**policy["data"])
    net.load_state_dict(policy["state"])
    net.set_training_mode(False)
    return net


class SearchWorker:
    """A Ray actor's state: its own model session (onnxruntime; the search's torch twin, where configured, is built
    from it on the actor's device).

    :param model_path: ``tinyphysics.onnx``, where the actor's node reads it
    :param threads: onnxruntime threads (the CPUs the actor reserved)
    """

    def __init__(self, model_path: Path, threads: int):
        self.model = PhysicsModel(model_path, threads)

    def episode(
        self, config: SearchConfig, policy: dict, segments: list[Segment], steps: int, played: np.ndarray, warmup_steers: bool
    ) -> tuple[Episode, dict]:
        """The local collector's episode (:func:`search_episode`) over ``segments``, with the learner's policy, which
        the segments in ``played`` play (DAgger); ``warmup_steers`` as there.

        :return: the episode's steps and the model calls and rows they cost
        """
        net = rebuild(policy)
        search = GuidedMCTS(config, policy=partial(policy_mean, net), value=partial(policy_value, net))
        before = self.model.stats()
        student = partial(policy_mean, net)
        episode = list(search_episode(self.model, segments, search, steps, student, played, warmup_steers))
        return episode, {k: v - before[k] for k, v in self.model.stats().items()}


def merge(episodes: list[Episode]) -> Episode:
    """The actors' episodes as one: each step's batches and rewards concatenated in the actors' order, so the learner
    sees the rows as a local search over all the segments would give them."""
    steps = []
    for parts in zip(*episodes, strict=True):
        fields = [np.concatenate([getattr(batch, f) for batch, _ in parts]) for f in ("obs", "actions", "target", "value")]
        steps.append((SearchBatch(*fields), np.concatenate([rewards for _, rewards in parts])))
    return steps


class RayCollector:
    """Ray actors that search ``n_workers`` segments each per iteration.

    :param model_path: ``tinyphysics.onnx``
    :param actors: how many actors
    :param address: the cluster (default: ``RAY_ADDRESS``, else a new local one)
    :param config: the search, whose torch backend (if set) gets the cluster's GPUs
    """

    def __init__(self, model_path: Path, actors: int, address: str | None, config: SearchConfig):
        self.ray = connect(address)
        gpus = cluster_gpus() / actors if config.backend == "torch" else 0.0
        self.actors = start_actors(SearchWorker, (Path(model_path).resolve(), 1), actors, num_gpus=gpus)

    def episode(
        self,
        config: SearchConfig,
        policy: ActorCriticPolicy,
        segments: list[Segment],
        steps: int,
        played: np.ndarray,
        warmup_steers: bool = False,
    ) -> tuple[Episode, dict[str, int]]:
        """Search ``segments``, split evenly over the actors in order, for ``steps`` control steps; the segments in
        ``played`` play the policy's action instead of the search's; ``warmup_steers`` as in :func:`search_episode`.

        An actor that dies costs only its part, which Ray searches again on the restarted actor, with the same result.

        :return: the merged episode and the model calls and rows it cost
        """
        share = -(-len(segments) // len(self.actors))
        shipped = self.ray.put(snapshot(policy))  # once for all the actors
        starts = range(0, len(segments), share)
        tasks = [(config, shipped, segments[i : i + share], steps, played[i : i + share], warmup_steers) for i in starts]
        found = list(map_actors(self.actors, "episode", tasks))
        spent = {k: sum(counts[k] for _, counts in found) for k in ("model_calls", "model_rows")}
        return merge([episode for episode, _ in found]), spent

    def shutdown(self) -> None:
        stop_actors(self.actors)
