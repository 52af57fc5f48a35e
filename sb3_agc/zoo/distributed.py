"""Evaluation sharded over Ray actors: each actor holds its own model session and runs the local evaluation on its
shards, so every segment's costs are the local run's, bit for bit (each segment keeps its own seeded stream)."""

from collections.abc import Callable
from pathlib import Path

from sb3_agc.actors import cluster_cpus, cluster_gpus, connect, map_actors, start_actors, stop_actors
from sb3_agc.search import SearchConfig
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import batches, evaluate
from sb3_agc.sim.segments import Segment
from sb3_agc.zoo.evaluation import make_factory


class EvalWorker:
    """A Ray actor's state: one model session and the controller factory, built once and used for every shard.

    :param model_path: ``tinyphysics.onnx``, where the actor's node reads it
    :param spec: what to evaluate, as :func:`~sb3_agc.zoo.evaluation.make_factory` takes it
    :param settings: search settings
    :param algo: a ``.zip``'s algorithm
    :param search: with a ``.zip``, plan around it
    :param threads: onnxruntime threads (the CPUs the actor reserved)
    """

    def __init__(self, model_path: Path, spec: str, settings: dict, algo: str | None, search: bool, threads: int):
        self.physics = PhysicsModel(model_path, threads)
        self.factory = make_factory(spec, settings, algo, search)

    def evaluate(self, index: int, segments: list[Path | Segment]) -> tuple[int, list[dict], dict[str, int]]:
        """The local evaluation of one shard, in one batch.

        :param index: the shard's place, returned with its results (shards finish in any order)
        :return: ``index``, the per-segment results and the model calls and rows they cost
        """
        before = self.physics.stats()
        results = evaluate(self.physics, segments, self.factory, batch_size=len(segments))
        return index, results, {k: v - before[k] for k, v in self.physics.stats().items()}


def eval_actors(
    model_path: Path,
    spec: str,
    settings: dict,
    algo: str | None = None,
    search: bool = False,
    config: SearchConfig | None = None,
    actors: int = 1,
) -> list:
    """``actors`` :class:`EvalWorker` actors on the connected cluster (:func:`~sb3_agc.actors.start_actors`: Ray restarts
    a dead one), each reserving one CPU; a torch-backend search shares the cluster's GPUs among them. Paths (model,
    controller or ``.zip`` files) must be readable by the workers where the driver reads them, as on one machine or a
    shared filesystem.

    :param config: the search ``spec`` plans with, if any
    """
    spec = str(Path(spec).resolve()) if Path(spec).is_file() else spec  # the workers may not share the driver's cwd
    gpus = cluster_gpus() / actors if config is not None and config.backend == "torch" else 0.0
    return start_actors(EvalWorker, (Path(model_path).resolve(), spec, settings, algo, search, 1), actors, num_gpus=gpus)


def run_shards(
    actors: list,
    segments: list[Path | Segment],
    batch_size: int = 256,
    on_batch: Callable[[list[dict]], None] | None = None,
) -> tuple[list[dict], dict[str, int]]:
    """The costs of the controller of ``actors`` (:func:`eval_actors`) on ``segments``, in shards of up to ``batch_size``
    segments (fewer, so that every actor gets one, when there are few): the batch that keeps the model at its batched
    rate. An actor that dies costs only its shard, which Ray runs again on the restarted actor.

    :param on_batch: called with each finished shard's results, in the order they finish
    :return: one result per segment in the order of ``segments``, and the model calls and rows spent
    """
    size = max(1, min(batch_size, -(-len(segments) // len(actors))))
    shards = list(batches([s.resolve() if isinstance(s, Path) else s for s in segments], size))
    found: dict[int, list[dict]] = {}
    totals = {"model_calls": 0, "model_rows": 0}
    for index, results, counts in map_actors(actors, "evaluate", list(enumerate(shards)), ordered=False):
        found[index] = results
        totals = {k: totals[k] + counts[k] for k in totals}
        if on_batch is not None:
            on_batch(results)
    return [r for index in range(len(shards)) for r in found[index]], totals


def evaluate_on_ray(
    model_path: Path,
    segments: list[Path | Segment],
    spec: str,
    settings: dict,
    algo: str | None = None,
    search: bool = False,
    config: SearchConfig | None = None,
    batch_size: int = 256,
    actors: int | None = None,
    address: str | None = None,
    on_batch: Callable[[list[dict]], None] | None = None,
) -> tuple[list[dict], dict[str, int]]:
    """The costs of ``spec`` on ``segments``, sharded over Ray actors (:func:`eval_actors`, :func:`run_shards`) that
    are ended when it returns.

    :param config: the search ``spec`` plans with, if any
    :param actors: how many actors (default: one per CPU of the cluster, at most one per segment)
    :param address: the cluster (default: ``RAY_ADDRESS``, else a new local one)
    :return: one result per segment in the order of ``segments``, and the model calls and rows spent
    """
    if not segments:
        return [], {"model_calls": 0, "model_rows": 0}
    connect(address)
    started = eval_actors(model_path, spec, settings, algo, search, config, min(actors or cluster_cpus(), len(segments)))
    try:
        return run_shards(started, segments, batch_size, on_batch)
    finally:
        stop_actors(started)
