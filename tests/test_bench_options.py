"""The planner benches' shared options end a bad model or data path with one line naming the bench."""

import importlib.util
import sys
from pathlib import Path

import pytest

spec = importlib.util.spec_from_file_location("options", Path(__file__).parents[1] / "bench" / "options.py")
options = importlib.util.module_from_spec(spec)
spec.loader.exec_module(options)


@pytest.mark.parametrize("flag", ["--model", "--data"])
def test_a_missing_path_ends_the_bench_with_one_line(tmp_path, monkeypatch, flag):
    monkeypatch.setattr(sys, "argv", ["bench/noise_cost.py"])
    args = options.planner_parser("doc", "pid").parse_args([flag, str(tmp_path / "missing")])
    with pytest.raises(SystemExit) as exit_:
        options.resolve(args)
    message = str(exit_.value.code)
    assert message.startswith("noise_cost: ") and "missing" in message and "\n" not in message
