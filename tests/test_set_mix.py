"""bench/set_mix.py carries per-stratum ratios to another set's mix, and reads agc-zoo eval's results files."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from sb3_agc.errors import AGCError

spec = importlib.util.spec_from_file_location("set_mix", Path(__file__).parents[1] / "bench" / "set_mix.py")
set_mix = importlib.util.module_from_spec(spec)
spec.loader.exec_module(set_mix)


def test_estimate_applies_each_stratum_ratio_to_the_target_mix():
    edges = np.array([100.0])
    pid = np.array([20.0, 40.0, 300.0])  # two easy segments (ratio 0.5), one hard (ratio 0.1)
    ctrl = np.array([10.0, 20.0, 30.0])
    strata = set_mix.stratum_of(pid, edges)
    assert strata.tolist() == [0, 0, 1]
    target = np.array([30.0, 30.0, 500.0, 700.0])  # a harder mix than the measured one
    sums = np.bincount(set_mix.stratum_of(target, edges), weights=target, minlength=2)
    expected = (0.5 * 60.0 + 0.1 * 1200.0) / 4
    assert set_mix.estimate(ctrl, pid, strata, sums, len(target)) == pytest.approx(expected)
    # the measured set's own mix gives back its own mean
    own = np.bincount(strata, weights=pid, minlength=2)
    assert set_mix.estimate(ctrl, pid, strata, own, len(pid)) == pytest.approx(ctrl.mean())


def test_read_costs_reads_jsonl_and_json(tmp_path):
    lines = [{"header": {"controller": "pid"}}, {"name": "a.csv", "total_cost": 1.5}, {"name": "b.csv", "total_cost": 2}]
    jsonl = tmp_path / "r.jsonl"
    jsonl.write_text("".join(json.dumps(r) + "\n" for r in lines))
    assert set_mix.read_costs(jsonl) == {"a.csv": 1.5, "b.csv": 2.0}
    whole = tmp_path / "r.json"
    whole.write_text(json.dumps({"controller": "pid", "segments": lines[1:]}))
    assert set_mix.read_costs(whole) == {"a.csv": 1.5, "b.csv": 2.0}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"controller": "pid"}))
    with pytest.raises(AGCError, match="not a results file"):
        set_mix.read_costs(bad)


@pytest.mark.parametrize("text", ["80,50", "0,50", "50,x", ""])
def test_bad_edges_are_refused(text):
    with pytest.raises(AGCError, match="--edges"):
        set_mix.parse_edges(text)
    assert set_mix.parse_edges("50,80.5").tolist() == [50.0, 80.5]
