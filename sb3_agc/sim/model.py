"""The TinyPhysics ONNX model behind one counted call."""

import os
from pathlib import Path

import numpy as np
import onnxruntime as ort

from sb3_agc.errors import AGCError


class PhysicsModel:
    """An onnxruntime session for ``tinyphysics.onnx`` that counts the calls and rows it evaluates.

    :param path: the ``.onnx`` file
    :param threads: onnxruntime intra-op threads; ``None`` reads ``AGC_THREADS``, and without it onnxruntime chooses
        (one per core). Set it to 1 per process when several runs share a machine: onnxruntime's pool spins while it
        waits, so oversubscribed cores slow every run down many times over.
    """

    def __init__(self, path: str | Path, threads: int | None = None):
        self.path = Path(path)
        if threads is None and os.environ.get("AGC_THREADS"):
            try:
                threads = int(os.environ["AGC_THREADS"])
            except ValueError:
                raise AGCError(f"AGC_THREADS={os.environ['AGC_THREADS']!r} is not a number of threads") from None
        if not self.path.is_file():
            raise AGCError(f"{self.path}: no such model file")
        options = ort.SessionOptions()
        options.log_severity_level = 3
        if threads is not None:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(self.path.read_bytes(), options, ["CPUExecutionProvider"])
        except Exception:  # onnxruntime raises several unrelated types for a bad file
            raise AGCError(f"{self.path}: not an ONNX model") from None
        inputs = {i.name for i in self.session.get_inputs()}
        if inputs != {"states", "tokens"}:
            raise AGCError(f"{self.path}: not the TinyPhysics model (its inputs are {sorted(inputs)})")
        self.calls = 0
        self.rows = 0

    def logits(self, states: np.ndarray, tokens: np.ndarray) -> np.ndarray:
        """Last-step logits ``[b, 1024]`` (float32) for ``states [b, 20, 4]`` float32 and ``tokens [b, 20]`` int64."""
        self.calls += 1
        self.rows += len(states)
        return self.session.run(None, {"states": states, "tokens": tokens})[0][:, -1]

    def count(self, model_calls: int, model_rows: int) -> None:
        """Count calls and rows that another session spent on this one's behalf (a Ray actor's search, say).

        :param model_calls: the calls, as :meth:`stats` names them
        :param model_rows: the rows
        """
        self.calls += model_calls
        self.rows += model_rows

    def stats(self) -> dict[str, int]:
        return {"model_calls": self.calls, "model_rows": self.rows}
