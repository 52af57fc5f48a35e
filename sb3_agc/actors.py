"""Ray, when asked for: the connection to a cluster, and actors that Ray itself restarts when they die.

Ray is the optional ``[ray]`` extra; nothing here imports it before it is asked for, so the package works without it.
"""

import os
from collections.abc import Iterator
from typing import Any

from sb3_agc.errors import AGCError

INSTALL_HINT = 'pip install "sb3-agc[ray]"'
RETRIES = 3  # deaths a task may cost before it is taken for the cause rather than the victim


def import_ray():
    """The ``ray`` module, or a one-line AGCError naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise AGCError(f"Ray is not installed: {INSTALL_HINT}") from None
    return ray


def connect(address: str | None = None):
    """Ray, initialised once per process: on the cluster at ``address``, else the one ``RAY_ADDRESS`` names, else a new
    local one. A process that already called ``ray.init`` keeps its cluster.

    :param address: a cluster address (``ray://host:10001``, ``host:6379`` or ``auto``)
    :return: the ``ray`` module
    """
    ray = import_ray()
    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS")
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False, configure_logging=False)
        except ConnectionError as e:
            raise AGCError(f"cannot reach the Ray cluster at {address}: {e}") from None
    return ray


def cluster_cpus() -> int:
    """The CPUs of the connected cluster (at least one)."""
    return max(1, int(import_ray().cluster_resources().get("CPU", 1)))


def cluster_gpus() -> float:
    """The GPUs of the connected cluster."""
    return float(import_ray().cluster_resources().get("GPU", 0))


def start_actors(cls: type, args: tuple, n: int, num_cpus: float = 1, num_gpus: float = 0) -> list:
    """``n`` Ray actors ``cls(*args)`` that Ray keeps alive itself: one that dies (its process killed, its node lost)
    is restarted with its constructor run again (``max_restarts=-1``), and the task it was running is run again on it
    (``max_task_retries``), so a death costs only that task. A task that dies ``RETRIES + 1`` times is an error.

    :param cls: the actor class (a plain class; it is made a Ray actor here)
    :param args: its constructor's arguments, small ones (Ray inlines them and keeps them for restarts)
    :param n: how many actors
    :param num_cpus: CPUs each actor reserves
    :param num_gpus: GPUs each actor reserves (fractions share one)
    :return: the actor handles
    """
    ray = import_ray()
    remote = ray.remote(num_cpus=num_cpus, num_gpus=num_gpus, max_restarts=-1, max_task_retries=RETRIES)(cls)
    return [remote.remote(*args) for _ in range(n)]


def map_actors(actors: list, method: str, tasks: list[tuple], ordered: bool = True) -> Iterator[Any]:
    """``actor.method(*task)`` for every task, each on a free actor (``ray.util.ActorPool``).

    Ray raises a task's own exception wrapped in a ``RayTaskError``; it is re-raised here as the task raised it. A task
    that outlived its retries, or an actor whose constructor failed (``RayActorError``), becomes a one-line AGCError.

    :param tasks: each task's arguments
    :param ordered: results in the order of ``tasks``, else as they finish
    :return: the tasks' results
    """
    ray = import_ray()
    pool = ray.util.ActorPool(actors)
    run = pool.map if ordered else pool.map_unordered
    try:
        yield from run(lambda actor, task: getattr(actor, method).remote(*task), tasks)
    except ray.exceptions.RayTaskError as e:
        raise e.cause from None
    except ray.exceptions.RayActorError:
        raise AGCError(f"a task killed its Ray actor {RETRIES + 1} times (or the actor could not start); giving up") from None


def stop_actors(actors: list) -> None:
    """End the actors (their cluster keeps running)."""
    ray = import_ray()
    for actor in actors:
        ray.kill(actor)
