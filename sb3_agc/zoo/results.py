"""Per-segment results written as they come (JSON lines), so that a killed evaluation can resume where it stopped."""

import dataclasses
import hashlib
import json
import os
import platform
from collections import Counter
from pathlib import Path

import numpy as np
import torch as th

from sb3_agc.errors import AGCError
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.segments import Segment

COSTS = ("lataccel_cost", "jerk_cost", "total_cost")


def is_result(record) -> bool:
    """Whether ``record`` is one segment's result as agc-zoo eval writes it: its name and every cost, as numbers."""
    return (
        isinstance(record, dict)
        and isinstance(record.get("name"), str)
        and all(isinstance(record.get(k), int | float) and not isinstance(record.get(k), bool) for k in COSTS)
    )


def rows_per_step(results: list[dict]) -> tuple[float | None, int]:
    """The budget beside a figure: model rows per control step and segment (1.2 for a plain controller, whose 480
    simulated steps include the warm-up), over the results that carry their segment's rows (lines written before
    agc-zoo kept them carry none), and how many do; ``None`` when none does."""
    counted = [r["model_rows"] for r in results if "model_rows" in r]
    if not counted:
        return None, 0
    return sum(counted) / (len(counted) * (COST_END_IDX - CONTROL_START_IDX)), len(counted)


def cpu_name(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name and its widest vector instructions (``"AMD EPYC (AVX-512)"``), which onnxruntime picks its
    kernels by: their float rounding can flip a sampled token, so costs are exact only between like CPUs. Empty where
    the system does not say."""
    try:
        first = cpuinfo.read_text().split("\n\n")[0]
    except OSError:
        return platform.processor()
    fields = dict(line.split(":", 1) for line in first.splitlines() if ":" in line)
    fields = {key.strip(): value.strip() for key, value in fields.items()}
    flags = set(fields.get("flags", "").split())
    isa = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else ""
    name = fields.get("model name", "")
    return f"{name} ({isa})" if name and isa else name or isa


def machine() -> str:
    """The machine a figure is measured on, as the tables name it: its architecture and CPU (:func:`cpu_name`), the CPUs
    this process may use and its GPUs (``"x86_64 AMD EPYC (AVX-512), 2 CPUs, no GPU"``, ``"x86_64 Intel(R) Xeon(R)
    Platinum 8480+ (AVX-512), 16 CPUs, NVIDIA H100 80GB HBM3"``)."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    names = Counter(th.cuda.get_device_name(i) for i in range(th.cuda.device_count())) if th.cuda.is_available() else {}
    gpus = ", ".join(name if n == 1 else f"{n} x {name}" for name, n in names.items()) or "no GPU"
    cpu = " ".join(part for part in (platform.machine(), cpu_name()) if part)
    return f"{cpu}, {cpus} CPU{'s' * (cpus != 1)}, {gpus}"


def data_identity(segments: list[Path | Segment]) -> dict[str, str]:
    """What ``segments`` hold, wherever they lie: each one's name and the sha256 of its content (a CSV's bytes, or a
    synthetic segment's arrays). Results recorded with it can be checked against the same data on any machine."""
    identity = {}
    for segment in segments:
        digest = hashlib.sha256()
        if isinstance(segment, Segment):
            for f in dataclasses.fields(Segment):
                if f.name != "name":
                    digest.update(np.ascontiguousarray(getattr(segment, f.name), dtype=np.float64).tobytes())
        else:
            digest.update(Path(segment).read_bytes())
        identity[segment.name] = digest.hexdigest()
    return identity


def with_defaults(stored, defaults):
    """``stored`` with the keys it lacks, at every depth where both are dicts, taken from ``defaults``."""
    if not isinstance(stored, dict) or not isinstance(defaults, dict):
        return stored
    return {**defaults, **{k: with_defaults(v, defaults.get(k)) for k, v in stored.items()}}


class ResultsLog:
    """A JSON-lines file: one header line saying what is evaluated, then one line per finished segment.

    Each batch's lines are flushed and synced as soon as the batch ends, so a kill loses at most the batch in flight.
    On resume, a torn last line (a kill mid-write) is cut off and the header must match the evaluation's.

    :param path: the ``.jsonl`` file
    :param header: what is evaluated (controller and settings); a resumed file must hold the same
    :param resume: continue an existing file instead of refusing to touch it
    :param defaults: header-shaped values that a key missing from a resumed file's header stands for: a setting added
        after the file was written, at its default, still describes that file's evaluation
    """

    def __init__(self, path: Path, header: dict, resume: bool = False, defaults: dict | None = None):
        self.path = Path(path)
        self.done: dict[str, dict] = {}
        header = json.loads(json.dumps(header, default=str))  # as it reads back
        if self.path.is_dir():
            raise AGCError(f"{self.path}: is a folder, not a results file")
        exists = self.path.is_file() and self.path.stat().st_size > 0
        if exists and not resume:
            raise AGCError(f"{self.path}: already holds results; pass --resume to continue it, or choose another file")
        if exists:
            self._read(header, json.loads(json.dumps(defaults or {}, default=str)))
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._write([{"header": header}])

    def _read(self, header: dict, defaults: dict) -> None:
        raw = self.path.read_bytes()
        complete = raw[: raw.rfind(b"\n") + 1]  # everything up to the last full line
        try:
            records = [json.loads(line) for line in complete.decode().splitlines()]
        except (UnicodeDecodeError, json.JSONDecodeError):
            records = None
        if records is None or not records or not isinstance(records[0], dict) or not all(map(is_result, records[1:])):
            raise AGCError(f"{self.path}: not a results file written by agc-zoo eval")
        if with_defaults(records[0].get("header"), defaults) != header:
            raise AGCError(f"{self.path}: holds results of another evaluation; its header differs from this one's")
        if len(complete) < len(raw):
            with open(self.path, "r+b") as f:
                f.truncate(len(complete))
        self.done = {r["name"]: r for r in records[1:]}

    def _write(self, records: list[dict]) -> None:
        with open(self.path, "a") as f:
            f.writelines(json.dumps(r) + "\n" for r in records)
            f.flush()
            os.fsync(f.fileno())

    def append(self, results: list[dict]) -> None:
        """Record a finished batch."""
        self._write(results)
        self.done.update((r["name"], r) for r in results)
