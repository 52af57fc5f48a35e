"""agc-zoo eval writes per-segment results as it goes, and --resume continues a killed evaluation."""

import json
import signal
import subprocess
import sys
import time

from agc_zoo.main import app
from typer.testing import CliRunner

runner = CliRunner()
CLI = [sys.executable, "-c", "from agc_zoo.main import main; main()"]


def names(path):
    return [json.loads(line).get("name") for line in path.read_text().splitlines()[1:]]


def test_a_killed_evaluation_resumes_where_it_stopped(tmp_path):
    full = tmp_path / "full.json"
    result = runner.invoke(app, ["eval", "pid", "--batch-size", "1", "--json", str(full)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    expected = json.loads(full.read_text())["segments"]

    log = tmp_path / "part.jsonl"
    process = subprocess.Popen([*CLI, "eval", "pid", "--batch-size", "1", "--jsonl", str(log)], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (log.is_file() and len(log.read_text().splitlines()) >= 3) and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    kept = names(log)
    assert 2 <= len(kept) < len(expected), "the kill should land mid-evaluation"
    with open(log, "a") as f:
        f.write('{"name": "000')  # a line torn by a kill mid-write

    before = log.read_bytes()
    again = runner.invoke(app, ["eval", "pid", "--jsonl", str(log)])
    assert again.exit_code != 0 and "pass --resume" in str(again.exception)
    other = runner.invoke(app, ["eval", "zero", "--jsonl", str(log), "--resume"])
    assert other.exit_code != 0 and "another evaluation" in str(other.exception)
    assert log.read_bytes() == before  # refused runs leave the file as it was

    resumed = tmp_path / "resumed.json"
    args = ["eval", "pid", "--batch-size", "4", "--jsonl", str(log), "--resume", "--json", str(resumed)]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    payload = json.loads(resumed.read_text())
    assert payload["segments"] == expected
    assert payload["stats"]["resumed_segments"] == len(kept)
    assert payload["stats"]["model_rows"] < json.loads(full.read_text())["stats"]["model_rows"]  # skipped, not redone
    # the budget covers every segment, the resumed ones by the rows their lines kept
    assert payload["stats"]["rows_segments"] == len(expected)
    assert payload["stats"]["rows_per_step"] == json.loads(full.read_text())["stats"]["rows_per_step"]
    assert names(log) == [s["name"] for s in expected]  # every segment once, the torn line gone


def test_resume_needs_a_results_file():
    result = runner.invoke(app, ["eval", "pid", "--resume"])
    assert result.exit_code != 0 and "--resume needs --jsonl" in str(result.exception)


def test_a_file_from_before_a_search_setting_existed_resumes_at_its_default(tmp_path):
    log = tmp_path / "search.jsonl"
    args = ["eval", "guided-mcts", "--num-segs", "1", "--set", "simulations=2", "--set", "wave=2", "--set", "horizon=2"]
    result = runner.invoke(app, [*args, "--jsonl", str(log)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    header, *lines = log.read_text().splitlines()
    old = json.loads(header)
    del old["header"]["search"]["warmup_draws"]  # as a file written before the setting was added
    log.write_text("\n".join([json.dumps(old), *lines]) + "\n")
    again = runner.invoke(app, [*args, "--jsonl", str(log), "--resume"], catch_exceptions=False)
    assert again.exit_code == 0 and "1 of 1 segments already done" in " ".join(again.output.split())
    other = runner.invoke(app, [*args, "--set", "warmup_draws=3", "--jsonl", str(log), "--resume"])
    assert other.exit_code != 0 and "another evaluation" in str(other.exception)
