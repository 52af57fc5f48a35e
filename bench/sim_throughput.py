"""Batched simulator throughput against the raw onnxruntime rate at the same batch size, measured in one run.

    python bench/sim_throughput.py [--data DIR] [--model FILE] [--steps N]

For B = 1, 16 and 128 it prints the rollout's segment-steps/s (PID controller, warm-up included), onnxruntime's own
rows/s on the same inputs shapes, and their ratio; then the wall time of evaluating 20 segments batched against one
segment at a time, and against the official loop's documented 0.55 s per segment. Last, for B = 1, 16, 128 and 1,024,
the torch twin's rows/s (last position only) beside onnxruntime's: forward alone, and forward + backward (windows/s,
each of which the search counts as three rows), on the CPU and, where torch sees one, on CUDA.
"""

import argparse
import itertools
import time

import numpy as np
import torch

from sb3_agc.controllers import controller_factory
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate, rollout
from sb3_agc.sim.segments import Segment, SegmentBatch, read_segment
from sb3_agc.sim.twin import TinyPhysicsTorch

OFFICIAL_S_PER_SEGMENT = 0.55


def segments(sources, n: int) -> list[Segment]:
    loaded = [s if isinstance(s, Segment) else read_segment(s) for s in sources]
    return list(itertools.islice(itertools.cycle(loaded), n))


def random_inputs(batch: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.normal(size=(batch, 20, 4)).astype(np.float32), rng.integers(0, 1024, size=(batch, 20))


def rate(call, batch: int, seconds: float) -> float:
    """Rows/s of ``call()`` on ``batch`` rows, after one warm-up call."""
    call()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        call()
        calls += 1
    return calls * batch / (time.perf_counter() - start)


def raw_rate(model: PhysicsModel, batch: int, seconds: float) -> float:
    states, tokens = random_inputs(batch)
    return rate(lambda: model.logits(states, tokens), batch, seconds)


def twin_rates(net: TinyPhysicsTorch, batch: int, seconds: float) -> tuple[float, float]:
    """The twin's forward rows/s and forward + backward windows/s (the gradient with respect to the steer inputs)."""
    states, tokens = (torch.from_numpy(x).to(net.head.device) for x in random_inputs(batch))
    sync = torch.cuda.synchronize if net.head.is_cuda else lambda: None

    def forward():
        with torch.inference_mode():
            net(states, tokens, last_only=True)
        sync()

    def backward():
        steer = states.clone().requires_grad_(True)
        net(steer, tokens, last_only=True).logsumexp(-1).sum().backward()
        sync()

    return rate(forward, batch, seconds), rate(backward, batch, seconds)


def sim_rate(model: PhysicsModel, segs: list[Segment], steps: int) -> float:
    sim = BatchSim(model, SegmentBatch.stack(segs))
    pid = controller_factory("pid")(sim)
    start = time.perf_counter()
    rollout(sim, pid, until=20 + steps)
    return steps * len(segs) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    model = PhysicsModel(resolve_model(args.model))
    sources = resolve_segments(args.data)

    print(f"{'B':>5} {'sim seg-steps/s':>16} {'raw rows/s':>11} {'ratio':>6}")
    for batch in (1, 16, 128):
        steps = args.steps if batch > 1 else 2 * args.steps
        sim = sim_rate(model, segments(sources, batch), steps)
        raw = raw_rate(model, batch, seconds=2.0)
        print(f"{batch:>5} {sim:>16.0f} {raw:>11.0f} {sim / raw:>6.2f}")

    twenty = segments(sources, 20)
    pid = controller_factory("pid")
    start = time.perf_counter()
    evaluate(model, twenty, pid, batch_size=20)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    evaluate(model, twenty, pid, batch_size=1)
    single = time.perf_counter() - start
    official = 20 * OFFICIAL_S_PER_SEGMENT
    print(
        f"20 segments: batched {batched:.2f} s, one at a time {single:.2f} s ({single / batched:.1f}x), "
        f"official loop ~{official:.1f} s ({official / batched:.1f}x)"
    )

    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    print(f"\ntorch twin ({torch.get_num_threads()} threads on the CPU) against onnxruntime, last position only")
    print(f"{'device':>6} {'B':>5} {'onnx rows/s':>12} {'twin rows/s':>12} {'ratio':>6} {'fwd+bwd windows/s':>18}")
    for device in devices:
        net = TinyPhysicsTorch.from_onnx(model.path, device)
        for batch in (1, 16, 128, 1024):
            raw = raw_rate(model, batch, seconds=2.0)
            forward, backward = twin_rates(net, batch, seconds=2.0)
            print(f"{device:>6} {batch:>5} {raw:>12.0f} {forward:>12.0f} {forward / raw:>6.2f} {backward:>18.0f}")


if __name__ == "__main__":
    main()
