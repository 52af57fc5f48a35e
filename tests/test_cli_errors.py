"""Bad input through the real ``agc-zoo`` console script: one line on stderr naming the culprit, no traceback."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import DATA_DIR, MODEL_PATH

from sb3_agc.zoo.results import machine

AGC_ZOO = shutil.which("agc-zoo", path=os.path.dirname(sys.executable))
GOOD = "00000.csv"  # sorted before the bad file, so the error must name the bad one, not the first
BAD = "00001.csv"


def run_cli(*args: str, cwd: Path, data: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``agc-zoo`` with the real model in AGC_MODEL, and AGC_DATA set to ``data`` or unset."""
    env = dict(os.environ, AGC_MODEL=str(MODEL_PATH), COLUMNS="300")
    env.pop("AGC_DATA", None)
    if data is not None:
        env["AGC_DATA"] = str(data)
    return subprocess.run([AGC_ZOO, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=300)


def segment_text() -> str:
    return (DATA_DIR / BAD).read_text()


def replace_field(text: str, row: int, column: str, value: str) -> str:
    """``text`` with one field of data row ``row`` (0-based, after the header) replaced."""
    lines = text.splitlines(keepends=True)
    header = lines[0].strip().split(",")
    fields = lines[row + 1].rstrip("\r\n").split(",")
    fields[header.index(column)] = value
    lines[row + 1] = ",".join(fields) + "\n"
    return "".join(lines)


def missing_column(text: str) -> str:
    header, rest = text.split("\n", 1)
    assert ",roll," in header
    return header.replace(",roll,", ",bank,") + "\n" + rest


def few_rows(text: str) -> str:
    return "".join(text.splitlines(keepends=True)[:51])  # header and 50 rows


BAD_FILES: dict[str, tuple[Callable[[str], str], str]] = {
    "missing-column": (missing_column, "missing column(s) roll"),
    "text-for-number": (lambda t: replace_field(t, 5, "vEgo", "fast"), "'fast' is not a number"),
    "nan": (lambda t: replace_field(t, 10, "vEgo", "nan"), "not a finite number"),
    "inf-target": (lambda t: replace_field(t, 300, "targetLateralAcceleration", "inf"), "not a finite number"),
    "blank-early-steer": (lambda t: replace_field(t, 20, "steerCommand", ""), "steerCommand"),
    "too-few-rows": (few_rows, "50 rows"),
    "empty-file": (lambda t: "", "empty"),
}


def bad_folder(tmp_path: Path, case: str) -> tuple[Path, Path, str]:
    """A data folder holding one good segment and one bad one: (folder, the offending path, expected words)."""
    mutate, words = BAD_FILES[case]
    folder = tmp_path / "data"
    folder.mkdir()
    shutil.copy(DATA_DIR / GOOD, folder / GOOD)
    (folder / BAD).write_text(mutate(segment_text()))
    return folder, folder / BAD, words


def assert_one_line_error(result: subprocess.CompletedProcess, culprit: Path, words: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stdout + result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("agc-zoo: error: ")
    assert str(culprit) in lines[0]
    assert words in lines[0]


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_segment_file(case, tmp_path):
    folder, culprit, words = bad_folder(tmp_path, case)
    out = tmp_path / "out.json"
    result = run_cli("eval", "pid", "--data", str(folder), "--json", str(out), cwd=tmp_path)
    assert_one_line_error(result, culprit, words)
    assert not out.exists()
    assert not list(tmp_path.glob(".out.json*"))


@pytest.mark.parametrize(
    ("case", "words"),
    [
        ("empty-folder", "holds no .csv segments"),
        ("no-csv-folder", "holds no .csv segments"),
        ("missing-folder", "no such data folder"),
        ("file-not-folder", "no such data folder"),
    ],
)
def test_bad_data_folder(case, words, tmp_path):
    folder = tmp_path / "data"
    if case == "empty-folder":
        folder.mkdir()
    elif case == "no-csv-folder":
        folder.mkdir()
        (folder / "notes.txt").write_text("not a segment")
    elif case == "file-not-folder":
        folder = tmp_path / "data.csv"
        shutil.copy(DATA_DIR / GOOD, folder)
    out = tmp_path / "out.json"
    result = run_cli("eval", "pid", "--data", str(folder), "--json", str(out), cwd=tmp_path)
    assert_one_line_error(result, folder, words)
    assert not out.exists()


@pytest.mark.parametrize(("case", "words"), [("missing", "no such model file"), ("not-onnx", "not an ONNX model")])
def test_bad_model_file(case, words, tmp_path):
    model = tmp_path / ("nonexistent.onnx" if case == "missing" else "x.onnx")
    if case == "not-onnx":
        model.write_text("this is not an onnx model\n")
    out = tmp_path / "out.json"
    result = run_cli("eval", "pid", "--data", str(DATA_DIR), "--model", str(model), "--json", str(out), cwd=tmp_path)
    assert_one_line_error(result, model, words)
    assert not out.exists()


def test_good_eval_writes_json(tmp_path, reference):
    out = tmp_path / "out.json"
    result = run_cli("eval", "pid", "--num-segs", "2", "--json", "out.json", cwd=tmp_path, data=DATA_DIR)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    payload = json.loads(out.read_text())
    assert set(payload) == {"controller", "data", "segments", "mean", "stats"}
    assert payload["controller"] == "pid"
    # The data is recorded by what it holds, not where it lies: each segment's name and the sha256 of its bytes.
    assert payload["data"] == {n: hashlib.sha256((DATA_DIR / n).read_bytes()).hexdigest() for n in ("00000.csv", "00001.csv")}
    assert [s["name"] for s in payload["segments"]] == ["00000.csv", "00001.csv"]
    for s in payload["segments"]:
        assert set(s) == {"name", "lataccel_cost", "jerk_cost", "total_cost", "model_rows"}
        assert s["model_rows"] == 480  # the PID's segment steps once per simulated step
        for key in ("lataccel_cost", "jerk_cost", "total_cost"):
            assert s[key] == pytest.approx(reference["pid"][s["name"]][key], rel=1e-9)
    for key in ("lataccel_cost", "jerk_cost", "total_cost"):
        assert payload["mean"][key] == pytest.approx(sum(s[key] for s in payload["segments"]) / 2)
    stats = {"wall_s", "model_calls", "model_rows", "rows_per_step", "rows_segments", "resumed_segments", "machine"}
    assert set(payload["stats"]) == stats and payload["stats"]["rows_segments"] == 2
    assert payload["stats"]["machine"] == machine()
    assert payload["stats"]["wall_s"] > 0
    assert payload["stats"]["model_rows"] == 2 * 480


def test_compare_refuses_a_json_that_is_not_saved_results(tmp_path):
    bad = tmp_path / "notes.json"
    bad.write_text('{"controller": "pid"}')
    result = run_cli("compare", "pid", str(bad), "--num-segs", "1", "--out", str(tmp_path / "t"), cwd=tmp_path, data=DATA_DIR)
    assert_one_line_error(result, bad, "not a results file written by agc-zoo eval --json")
    assert not (tmp_path / "t.csv").exists()


def test_thread_count_from_the_environment(monkeypatch):
    from sb3_agc.errors import AGCError
    from sb3_agc.sim.model import PhysicsModel

    monkeypatch.setenv("AGC_THREADS", "1")
    assert PhysicsModel(MODEL_PATH).session.get_session_options().intra_op_num_threads == 1
    monkeypatch.setenv("AGC_THREADS", "lots")
    with pytest.raises(AGCError, match="AGC_THREADS='lots' is not a number"):
        PhysicsModel(MODEL_PATH)


def test_train_reads_its_own_config_file_with_c(tmp_path):
    conf = tmp_path / "mine.yml"
    conf.write_text("CartPole-v1:\n  n_timesteps: 7\n")
    result = run_cli("train", "agc", "-c", str(conf), cwd=tmp_path)
    assert_one_line_error(result, conf, "has no TinyPhysics-v0 entry")


@pytest.mark.parametrize(
    "command",
    [
        ["eval", "pid", "--num-segs", "1", "--json", "{blocked}/out.json"],
        ["eval", "pid", "--num-segs", "1", "--jsonl", "{blocked}/out.jsonl"],
        ["compare", "pid", "--num-segs", "1", "--out", "{blocked}/table"],
        ["report", "pid", "--num-segs", "1", "--out", "{blocked}/report.html"],
        ["plot", "trajectories", "pid", "--out", "{blocked}/t.png"],
        ["train", "agc", "-n", "8", "-f", "{blocked}/logs"],
        ["export", "guided-mcts", "--format", "challenge", "--out", "{blocked}/controllers"],
    ],
)
def test_an_output_under_a_file_is_refused_before_any_work(command, tmp_path):
    blocked = tmp_path / "notes.txt"
    blocked.write_text("a file where a folder should be\n")
    result = run_cli(*(arg.format(blocked=blocked) for arg in command), cwd=tmp_path, data=DATA_DIR)
    assert_one_line_error(result, blocked, "is a file")
    assert blocked.read_text() == "a file where a folder should be\n"  # never lost or overwritten


def test_a_missing_model_file_is_refused_by_export(tmp_path):
    missing = tmp_path / "nope.onnx"
    result = run_cli("export", "guided-mcts", "--format", "challenge", "--out", "out", "--model", str(missing), cwd=tmp_path)
    assert_one_line_error(result, missing, "no such model file")
    assert not (tmp_path / "out").exists()


def trained_copy(tmp_path: Path) -> Path:
    """A copy of the committed PPO model's folder (its model, args.yml and VecNormalize statistics)."""
    source = Path(__file__).parents[1] / "zoo_results" / "models" / "PPO"
    folder = tmp_path / "PPO"
    (folder / "TinyPhysics-v0").mkdir(parents=True)
    shutil.copy(source / "TinyPhysics-v0.zip", folder)
    for name in ("args.yml", "config.yml", "vecnormalize.pkl"):
        shutil.copy(source / "TinyPhysics-v0" / name, folder / "TinyPhysics-v0")
    return folder


@pytest.mark.parametrize(
    ("damaged", "text", "words"),
    [
        ("vecnormalize.pkl", "not a pickle", "not a VecNormalize file"),
        ("args.yml", "seed: [0\n", "not a run record"),
    ],
)
def test_a_damaged_file_beside_a_model_is_refused(damaged, text, words, tmp_path):
    folder = trained_copy(tmp_path)
    path = folder / "TinyPhysics-v0" / damaged
    path.write_text(text)
    out = tmp_path / "table"
    result = run_cli(
        "compare", str(folder / "TinyPhysics-v0.zip"), "--num-segs", "1", "--out", str(out), cwd=tmp_path, data=DATA_DIR
    )
    assert_one_line_error(result, path, words)
    assert not out.with_suffix(".csv").exists()


def test_results_without_their_costs_are_refused(tmp_path):
    saved = tmp_path / "pid.json"
    assert run_cli("eval", "pid", "--num-segs", "1", "--json", str(saved), cwd=tmp_path, data=DATA_DIR).returncode == 0
    payload = json.loads(saved.read_text())
    del payload["segments"][0]["total_cost"]
    saved.write_text(json.dumps(payload))
    result = run_cli("compare", str(saved), "--num-segs", "1", "--out", str(tmp_path / "t"), cwd=tmp_path, data=DATA_DIR)
    assert_one_line_error(result, saved, "not a results file written by agc-zoo eval --json")

    lines = tmp_path / "pid.jsonl"
    assert run_cli("eval", "pid", "--num-segs", "1", "--jsonl", str(lines), cwd=tmp_path, data=DATA_DIR).returncode == 0
    header, result_line = lines.read_text().splitlines()
    lines.write_text(header + "\n" + json.dumps({"name": json.loads(result_line)["name"]}) + "\n")
    result = run_cli("eval", "pid", "--num-segs", "2", "--jsonl", str(lines), "--resume", cwd=tmp_path, data=DATA_DIR)
    assert_one_line_error(result, lines, "not a results file written by agc-zoo eval")
