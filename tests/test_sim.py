"""The batched simulator reproduces the official costs exactly, batched or not, and branches leave it untouched."""

import csv

import numpy as np
import pytest

from sb3_agc.controllers import controller_factory
from sb3_agc.errors import AGCError
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import BINS, COST_END_IDX, encode
from sb3_agc.sim.rollout import evaluate, rollout
from sb3_agc.sim.segments import SegmentBatch, official_seed, read_segment

COSTS = ("lataccel_cost", "jerk_cost", "total_cost")


def assert_reference(results, reference, controller):
    assert len(results) == 12
    for r in results:
        for key in COSTS:
            assert r[key] == pytest.approx(reference[controller][r["name"]][key], abs=1e-9), (r["name"], key)


@pytest.mark.parametrize("controller", ["pid", "zero"])
@pytest.mark.parametrize("batch_size", [12, 1])
def test_reference_costs(model, segment_files, reference, controller, batch_size):
    results = evaluate(model, segment_files, controller_factory(controller), batch_size=batch_size)
    assert [r["name"] for r in results] == [f.name for f in segment_files]
    assert_reference(results, reference, controller)


def test_seed_follows_the_official_path_convention():
    assert official_seed("00000.csv") == int(__import__("hashlib").md5(b"data/00000.csv").hexdigest(), 16) % 10**4


def test_tokenizer_round_trip_is_the_official_one():
    assert encode(np.array([-9.0, -5.0, 0.0, 5.0, 9.0])).tolist() == [0, 0, 512, 1023, 1023]
    assert encode(BINS).tolist() == list(range(1024))
    assert BINS.dtype == np.float64


def test_branch_never_touches_the_official_stream(model, segment_files, reference):
    segments = [read_segment(f) for f in segment_files[:3]]
    sim = BatchSim(model, SegmentBatch.stack(segments))
    pid = controller_factory("pid")(sim)
    rollout(sim, pid, until=150)
    rows = np.repeat(np.arange(3), 4)
    branch = sim.branch(rows, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    while branch.t < 200:
        branch.step(rng.uniform(-2, 2, len(branch)))
    assert branch.t == 200 and sim.t == 150
    rollout(sim, pid)
    costs = sim.costs()
    for i, s in enumerate(segments):
        assert costs["total_cost"][i] == pytest.approx(reference["pid"][s.name]["total_cost"], abs=1e-9)


def test_branches_with_the_same_seed_agree(model, segment_files):
    sim = BatchSim(model, SegmentBatch.stack([read_segment(segment_files[0])]))
    rollout(sim, controller_factory("pid")(sim), until=120)
    runs = []
    for _ in range(2):
        branch = sim.branch(np.zeros(5, dtype=int), np.random.default_rng(7))
        for _ in range(10):
            branch.step(np.full(5, 0.3))
        runs.append(branch.lataccel[:, 120:130].copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert len(np.unique(runs[0][:, -1])) > 1  # rows draw independently


def test_step_costs_add_up_to_the_total(model, segment_files):
    sim = BatchSim(model, SegmentBatch.stack([read_segment(f) for f in segment_files[:4]]))
    pid = controller_factory("pid")(sim)
    total = np.zeros(4)
    while sim.t < COST_END_IDX:
        t = sim.t
        sim.step(pid.update(*sim.inputs()))
        total += sim.step_cost(t)
    np.testing.assert_allclose(total, sim.costs()["total_cost"], rtol=1e-12)


def test_model_counts_rows(model, segment_files):
    before = model.stats()
    evaluate(model, segment_files[:2], controller_factory("zero"))
    after = model.stats()
    assert after["model_calls"] - before["model_calls"] == COST_END_IDX - 20
    assert after["model_rows"] - before["model_rows"] == 2 * (COST_END_IDX - 20)


def test_evaluation_holds_one_batch_at_a_time(model, segment_files, monkeypatch):
    """Thousands of segments run in bounded memory: no model call ever carries more than one batch's rows."""
    sizes = []
    logits = model.logits

    def recording(states, tokens):
        sizes.append(len(states))
        return logits(states, tokens)

    monkeypatch.setattr(model, "logits", recording)
    results = evaluate(model, segment_files[:5], controller_factory("zero"), batch_size=2)
    assert len(results) == 5
    assert max(sizes) == 2 and sorted(set(sizes)) == [1, 2]


def test_a_branch_knows_only_what_a_controller_sees(model, segment_files):
    """The logged warm-up steers are played but never shown: a branch holds the controller's own warm-up outputs."""
    sim = BatchSim(model, SegmentBatch.stack([read_segment(f) for f in segment_files[:2]]))
    rollout(sim, controller_factory("zero")(sim), until=110)
    warmup = slice(20, 100)
    assert np.abs(sim.action[:, warmup]).max() > 0.01  # the logged steers were played
    branch = sim.branch(np.array([0, 1, 1]), np.random.default_rng(0))
    assert np.all(branch.action[:, warmup] == 0.0)  # the zero controller asked for 0
    np.testing.assert_array_equal(branch.action[:, 100:110], sim.action[[0, 1, 1], 100:110])


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda rows: rows.__setitem__(3, rows[3][:1] + ["1e300"] + rows[3][2:]), "column vEgo: 1e\\+300 is outside"),
        (lambda rows: rows.__setitem__(5, ["0.1"] + rows[5][1:]), "column t: 0.1 does not follow"),
    ],
)
def test_implausible_segments_are_named(tmp_path, segment_files, edit, message):
    rows = list(csv.reader(segment_files[0].read_text().splitlines()))
    edit(rows)
    bad = tmp_path / "00000.csv"
    bad.write_text("\n".join(",".join(r) for r in rows) + "\n")
    with pytest.raises(AGCError, match=message):
        read_segment(bad)
