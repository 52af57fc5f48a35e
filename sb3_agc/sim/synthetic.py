"""A seeded generator of segments shaped like the challenge's real ones.

Each channel is smooth noise: white noise through two first-order low-pass stages (a critically damped filter), scaled
to a per-segment level drawn from ranges fitted to real segments. Speed integrates the forward acceleration; the logged
steer of the warm-up rows is a noisy linear map of the target, as in the real logs, and is blank after them.
"""

import numpy as np

from sb3_agc.sim.constants import CONTROL_START_IDX, DEL_T
from sb3_agc.sim.segments import Segment


def smooth_noise(rng: np.random.Generator, rows: int, tau_s: float) -> np.ndarray:
    """Unit-variance noise low-passed twice with time constant ``tau_s`` seconds, started from its stationary state."""
    phi = np.exp(-DEL_T / tau_s)
    burn_in = int(5 * tau_s / DEL_T) + 1
    x = rng.standard_normal(rows + burn_in)
    for _ in range(2):
        y = np.empty_like(x)
        acc = 0.0
        for k, value in enumerate(x):
            acc = phi * acc + value
            y[k] = acc
        x = y
    x = x[burn_in:]
    return (x - x.mean()) / (x.std() + 1e-12)


def synthetic_segment(index: int, seed: int = 0, rows: int = 600) -> Segment:
    """Segment ``index`` of the synthetic set ``seed``; the same arguments always give the same segment."""
    rng = np.random.default_rng([seed, index])
    highway = rng.random() < 0.5
    if highway:
        v0, a_sd = rng.uniform(20.0, 35.0), rng.uniform(0.05, 0.3)
    else:
        v0, a_sd = rng.uniform(2.0, 20.0), rng.uniform(0.3, 1.0)
    a_ego = a_sd * smooth_noise(rng, rows, rng.uniform(1.0, 4.0))
    v_ego = v0 + np.cumsum(a_ego) * DEL_T
    v_ego -= min(0.0, v_ego.min())

    roll = rng.normal(0.02, 0.025) + np.exp(rng.uniform(np.log(0.003), np.log(0.04))) * smooth_noise(
        rng, rows, rng.uniform(3.0, 15.0)
    )

    level = np.exp(rng.uniform(np.log(0.04), np.log(1.0)))
    target = rng.normal(0.0, 0.3) * level + level * smooth_noise(rng, rows, rng.uniform(0.5, 1.8))
    target += rng.uniform(0.004, 0.015) * smooth_noise(rng, rows, 0.15)
    target = np.clip(target, -4.0, 4.0)

    gain, offset = rng.uniform(0.3, 0.8), rng.normal(0.0, 0.2)
    steer_command = -(gain * target + offset + 0.02 * rng.standard_normal(rows))
    steer_command[CONTROL_START_IDX:] = np.nan
    name = f"synthetic-{seed}-{index:05d}.csv"
    return Segment.from_columns(name, v_ego, a_ego, roll, target, steer_command)


def synthetic_segments(count: int, seed: int = 0) -> list[Segment]:
    return [synthetic_segment(i, seed) for i in range(count)]
