"""Driving segments: reading and checking the challenge's CSV files, and stacking them for a batch."""

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_agc.errors import AGCError
from sb3_agc.sim.constants import ACC_G, CONTEXT_LENGTH, CONTROL_START_IDX, COST_END_IDX, FUTURE_PLAN_STEPS

COLUMNS = ("vEgo", "aEgo", "roll", "targetLateralAcceleration", "steerCommand")
# Bounds far outside anything a car logs (the challenge's data stay within about 40 m/s, 5 m/s^2, 0.2 rad and a steer
# of 2), so that a corrupt value is named instead of silently giving a finite but meaningless cost.
LIMITS = {"vEgo": 1e3, "aEgo": 1e3, "roll": math.pi, "targetLateralAcceleration": 1e3, "steerCommand": 1e3}


def official_seed(name: str) -> int:
    """The seed the official evaluation uses for a file, whose path it sees as ``data/<name>``."""
    return int(hashlib.md5(f"data/{name}".encode()).hexdigest(), 16) % 10**4


@dataclass(frozen=True)
class Segment:
    """One segment in the simulator's convention (roll as lateral acceleration, steer right-positive).

    :param name: file name, e.g. ``00000.csv``; it fixes the official RNG seed
    :param roll_lataccel: ``sin(roll) * 9.81`` per row
    :param v_ego: forward speed per row (m/s)
    :param a_ego: forward acceleration per row (m/s^2)
    :param target: target lateral acceleration per row (m/s^2)
    :param steer: logged steer per row, right-positive; only rows before CONTROL_START_IDX are used
    """

    name: str
    roll_lataccel: np.ndarray
    v_ego: np.ndarray
    a_ego: np.ndarray
    target: np.ndarray
    steer: np.ndarray

    @property
    def seed(self) -> int:
        return official_seed(self.name)

    def __len__(self) -> int:
        return len(self.target)

    @classmethod
    def from_columns(cls, name: str, v_ego, a_ego, roll, target, steer_command) -> "Segment":
        """Build a segment from the CSV's columns (roll in radians, steerCommand left-positive)."""
        return cls(
            name=name,
            roll_lataccel=np.sin(np.asarray(roll, dtype=np.float64)) * ACC_G,
            v_ego=np.asarray(v_ego, dtype=np.float64),
            a_ego=np.asarray(a_ego, dtype=np.float64),
            target=np.asarray(target, dtype=np.float64),
            steer=-np.asarray(steer_command, dtype=np.float64),
        )


def _number(text: str, path: Path, row: int, column: str, blank_ok: bool) -> float:
    if text.strip() == "" and blank_ok:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise AGCError(f"{path}: row {row}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(value) and not blank_ok:
        raise AGCError(f"{path}: row {row}, column {column}: {text!r} is not a finite number")
    return value


def read_segment(path: str | Path) -> Segment:
    """Read and check one segment CSV.

    Every column must be numeric on every row, except ``steerCommand``, which the challenge leaves blank from row
    CONTROL_START_IDX on. A segment needs at least COST_END_IDX rows, since the cost window ends there.
    """
    path = Path(path)
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise AGCError(f"{path}: the file is empty")
            header = [h.strip() for h in header]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise AGCError(f"{path}: missing column(s) {', '.join(missing)}")
            index = [header.index(c) for c in COLUMNS]
            columns: list[list[float]] = [[] for _ in COLUMNS]
            time = header.index("t") if "t" in header else None
            last = -math.inf
            for row, fields in enumerate(reader):
                if len(fields) < len(header):
                    raise AGCError(f"{path}: row {row} has {len(fields)} fields, the header has {len(header)}")
                for values, column, i in zip(columns, COLUMNS, index, strict=True):
                    blank_ok = column == "steerCommand" and row >= CONTROL_START_IDX
                    values.append(_number(fields[i], path, row, column, blank_ok))
                    if abs(values[-1]) > LIMITS[column]:
                        raise AGCError(f"{path}: row {row}, column {column}: {values[-1]:g} is outside +-{LIMITS[column]:g}")
                if time is not None:
                    now = _number(fields[time], path, row, "t", False)
                    if now <= last:
                        raise AGCError(f"{path}: row {row}, column t: {now:g} does not follow {last:g} (rows out of order)")
                    last = now
    except OSError as e:
        raise AGCError(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise AGCError(f"{path}: not a text CSV file") from None
    if len(columns[0]) < COST_END_IDX:
        raise AGCError(f"{path}: {len(columns[0])} rows, a segment needs at least {COST_END_IDX}")
    return Segment.from_columns(path.name, *columns)


def as_segment(source: "str | Path | Segment") -> Segment:
    """A segment as given, or read from its CSV (the entries of :func:`~sb3_agc.sim.assets.resolve_segments`)."""
    return source if isinstance(source, Segment) else read_segment(source)


def list_segments(folder: str | Path) -> list[Path]:
    """The segment CSVs of a folder, sorted by name as the official evaluation sorts them."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AGCError(f"{folder}: no such data folder")
    files = sorted(p for p in folder.iterdir() if p.suffix == ".csv" and p.is_file())
    if not files:
        raise AGCError(f"{folder}: the data folder holds no .csv segments")
    return files


@dataclass(frozen=True)
class SegmentBatch:
    """Segments stacked into ``[S, T]`` arrays, padded past each segment's end with its last row.

    The padding covers the future plan of the last cost step, so plans can be sliced without checks; ``length`` keeps
    the true lengths for the official, shorter plans at the end of a segment.

    :param names: file names, one per segment
    :param length: true number of rows per segment
    :param roll_lataccel: ``[S, T]``; likewise ``v_ego``, ``a_ego``, ``target``, ``steer``
    :param states32: ``[S, T, 3]`` float32 model inputs ``(roll_lataccel, v_ego, a_ego)``
    :param uniforms: ``[S, T]`` the official RNG stream: the draw of step ``t`` is ``uniforms[:, t]``
    """

    names: list[str]
    length: np.ndarray
    roll_lataccel: np.ndarray
    v_ego: np.ndarray
    a_ego: np.ndarray
    target: np.ndarray
    steer: np.ndarray
    states32: np.ndarray
    uniforms: np.ndarray

    @classmethod
    def stack(cls, segments: list[Segment]) -> "SegmentBatch":
        if not segments:
            raise AGCError("no segments to simulate")
        width = max(COST_END_IDX, max(len(s) for s in segments)) + FUTURE_PLAN_STEPS

        def pad(field: str) -> np.ndarray:
            out = np.empty((len(segments), width))
            for i, s in enumerate(segments):
                values = getattr(s, field)
                out[i, : len(values)] = values
                out[i, len(values) :] = values[-1]
            return out

        arrays = {f: pad(f) for f in ("roll_lataccel", "v_ego", "a_ego", "target", "steer")}
        states32 = np.stack([arrays["roll_lataccel"], arrays["v_ego"], arrays["a_ego"]], axis=-1).astype(np.float32)
        uniforms = np.zeros((len(segments), width))
        for i, s in enumerate(segments):
            # One draw per step from CONTEXT_LENGTH on, warm-up included, from a stream seeded as the official one.
            uniforms[i, CONTEXT_LENGTH:] = np.random.RandomState(s.seed).random_sample(width - CONTEXT_LENGTH)
        return cls(
            names=[s.name for s in segments],
            length=np.array([len(s) for s in segments]),
            states32=states32,
            uniforms=uniforms,
            **arrays,
        )
