"""Ray, when asked for: the connection to a cluster, and a pool of actors that re-runs a dead actor's task elsewhere.

Ray is the optional ``[ray]`` extra; nothing here imports it before it is asked for, so the package works without it.
"""

import collections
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


class ActorPool:
    """``n`` Ray actors of one class, each running one task at a time.

    A task whose actor dies (its process killed, its node lost) costs only that task: a fresh actor replaces the dead
    one and the task runs again, as Ray users expect of a fault-tolerant map. An exception raised by the task itself
    is the caller's, re-raised as it was.

    :param cls: the actor class (a plain class; it is made a Ray actor here)
    :param args: its constructor's arguments
    :param n: how many actors
    :param num_cpus: CPUs each actor reserves
    :param num_gpus: GPUs each actor reserves (fractions share one)
    """

    def __init__(self, cls: type, args: tuple, n: int, num_cpus: float = 1, num_gpus: float = 0):
        self.ray = import_ray()
        self.remote = self.ray.remote(cls).options(num_cpus=num_cpus, num_gpus=num_gpus)
        self.args = tuple(self.ray.put(a) for a in args)  # shipped once, shared by every actor and replacement
        self.actors = [self.remote.remote(*self.args) for _ in range(n)]
        self.restarts = 0

    def __len__(self) -> int:
        return len(self.actors)

    def map(self, method: str, tasks: list[tuple]) -> Iterator[tuple[int, Any]]:
        """Run ``actor.method(*task)`` for every task, each on a free actor.

        :param tasks: each task's arguments
        :return: ``(index of the task, its result)`` as the tasks finish
        """
        pending = collections.deque(range(len(tasks)))
        idle = collections.deque(range(len(self.actors)))
        running: dict = {}  # object ref -> (actor slot, task index)
        deaths = collections.Counter()
        while pending or running:
            while pending and idle:
                slot, index = idle.popleft(), pending.popleft()
                running[getattr(self.actors[slot], method).remote(*tasks[index])] = (slot, index)
            [ref], _ = self.ray.wait(list(running), num_returns=1)
            slot, index = running.pop(ref)
            try:
                result = self.ray.get(ref)
            except self.ray.exceptions.RayActorError:
                deaths[index] += 1
                if deaths[index] > RETRIES:
                    raise AGCError(f"a task killed {deaths[index]} Ray actors in a row; giving up on it") from None
                self.actors[slot] = self.remote.remote(*self.args)
                self.restarts += 1
                pending.appendleft(index)
                idle.append(slot)
                continue
            except self.ray.exceptions.RayTaskError as e:
                raise e.cause from None
            idle.append(slot)
            yield index, result

    def shutdown(self) -> None:
        """End the actors (their cluster keeps running)."""
        for actor in self.actors:
            self.ray.kill(actor)
        self.actors = []
