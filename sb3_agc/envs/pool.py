"""The segments an environment samples from, loaded on first use and kept."""

from pathlib import Path

import numpy as np

from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, as_segment


class SegmentPool:
    """A list of segment sources (CSV paths or built-in segments), each read once.

    :param sources: the candidates
    """

    def __init__(self, sources: list[Path | Segment]):
        if not sources:
            raise AGCError("no segments to sample from")
        self.sources = sources
        self._loaded: dict[int, Segment] = {}

    @classmethod
    def resolve(cls, data: str | Path | None = None, segment: str | None = None, num_segs: int | None = None):
        """The pool for the env options ``data``, ``segment`` (one file name) and ``num_segs`` (the first N)."""
        sources = resolve_segments(data, num_segs)
        if segment is not None:
            sources = [s for s in sources if (s.name if isinstance(s, Segment) else Path(s).name) == segment]
            if not sources:
                raise AGCError(f"segment {segment!r} is not in the data")
        return cls(sources)

    def __len__(self) -> int:
        return len(self.sources)

    def get(self, index: int) -> Segment:
        if index not in self._loaded:
            source = self.sources[index]
            self._loaded[index] = as_segment(source)
        return self._loaded[index]

    def sample(self, rng: np.random.Generator, n: int) -> list[Segment]:
        return [self.get(int(i)) for i in rng.integers(len(self), size=n)]


def load_model(model: str | Path | PhysicsModel | None) -> PhysicsModel:
    return model if isinstance(model, PhysicsModel) else PhysicsModel(resolve_model(model))
