"""agc-zoo train, eval and compare end to end on tiny budgets, in rl-zoo3's layout."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from agc_zoo.main import app
from conftest import ROOT
from typer.testing import CliRunner

from sb3_agc.errors import AGCError
from sb3_agc.sim.segments import Segment
from sb3_agc.zoo.results import machine
from sb3_agc.zoo.training import CONFIGS, next_run_folder, parse_params, read_config, split_segments

runner = CliRunner()
TINY = {
    "AlphaGoControl": [
        "n_workers:2",
        "episode_steps:4",
        "batch_size:8",
        "mcts_simulations:2",
        "bc_steps:2",
        "eval_freq:16",
        "search_kwargs:dict(samples=2, horizon=1)",
    ],
    "PPO": ["n_envs:2", "n_steps:8", "batch_size:16", "n_epochs:1", "eval_freq:16"],
}


def train(tmp_path, algo: str):
    args = [
        "train",
        algo,
        "-n",
        "16",
        "--log-folder",
        str(tmp_path / "logs"),
        "--eval-segs",
        "2",
        "--synthetic",
        "2",
        "-params",
        *TINY[algo],
    ]
    return runner.invoke(app, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("zoo")
    for algo in TINY:
        result = train(tmp, algo)
        assert result.exit_code == 0, result.output
    return tmp


@pytest.mark.parametrize("algo", list(TINY))
def test_train_writes_the_rl_zoo3_layout(trained, algo):
    run = trained / "logs" / algo.lower() / "TinyPhysics-v0_1"
    for name in ("TinyPhysics-v0.zip", "best_model.zip", "evaluations.npz", "0.monitor.csv"):
        assert (run / name).is_file(), name
    config = yaml.safe_load((run / "TinyPhysics-v0" / "config.yml").read_text())
    args = yaml.safe_load((run / "TinyPhysics-v0" / "args.yml").read_text())
    assert config["n_timesteps"] == 16 and args["seed"] == 0 and args["model_rows"] > 0 and args["machine"] == machine()
    assert len(np.load(run / "evaluations.npz")["timesteps"]) >= 1


def test_a_second_run_gets_the_next_id(trained):
    assert next_run_folder(trained / "logs", "ppo") == trained / "logs" / "ppo" / "TinyPhysics-v0_2"
    assert next_run_folder(trained / "logs", "a0c") == trained / "logs" / "alphazerocontrol" / "TinyPhysics-v0_1"


def test_eval_and_compare_trained_models(trained, tmp_path, reference, segment_files):
    agc = trained / "logs" / "alphagocontrol" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip"
    ppo = trained / "logs" / "ppo" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip"
    out = tmp_path / "agc.json"
    result = runner.invoke(app, ["eval", str(agc), "--num-segs", "2", "--json", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert len(json.loads(out.read_text())["segments"]) == 2

    searched = tmp_path / "agc-search.json"
    args = ["eval", str(agc), "--search", "--num-segs", "1", "--json", str(searched)]
    args += ["--set", "simulations=4", "--set", "wave=4", "--set", "depth=1", "--set", "horizon=3"]  # a cheap search
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert json.loads(searched.read_text())["search"]["prior"] == "policy"

    prefix = tmp_path / "table"
    args = ["compare", "pid", str(agc), str(ppo), str(out), "--num-segs", "2", "--out", str(prefix)]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(open(prefix.with_suffix(".csv"))))
    assert [r["controller"] for r in rows] == ["pid", "AlphaGoControl", "PPO", "AlphaGoControl"]
    assert rows[3]["total_cost mean"] == rows[1]["total_cost mean"]  # the eval's saved results, reused
    assert rows[3]["train env steps"] == ""
    pid_mean = np.mean([reference["pid"][n]["total_cost"] for n in ("00000.csv", "00001.csv")])
    assert float(rows[0]["total_cost mean"]) == pytest.approx(pid_mean, abs=1e-9)
    assert int(rows[1]["train env steps"]) == 16 and int(rows[1]["train model rows"]) > 0
    # the evaluation's own budget: a policy steps the simulator once per step (480 rows over 400 control steps)
    assert [float(r["eval rows/step"]) for r in rows] == [1.2] * 4
    assert "| pid |" in prefix.with_suffix(".md").read_text()
    # where each figure was measured: the training run's machine, from its args.yml, and the evaluation's
    assert [r["train machine"] for r in rows] == ["", machine(), machine(), ""]
    assert [r["eval machine"] for r in rows] == [machine()] * 4

    # Records from before agc-zoo kept the machine name it only through --machine.
    old_json, old_run = tmp_path / "unrecorded.json", tmp_path / "unrecorded" / "ppo"
    payload = json.loads(out.read_text())
    del payload["stats"]["machine"]
    old_json.write_text(json.dumps(payload))
    shutil.copytree(ppo.parent, old_run)
    record = old_run / "TinyPhysics-v0" / "args.yml"
    record.write_text(yaml.safe_dump({k: v for k, v in yaml.safe_load(record.read_text()).items() if k != "machine"}))
    for named, shown in [([], "not recorded"), (["--machine", "a 2-core box"], "a 2-core box")]:
        args = ["compare", str(old_json), str(old_run / "TinyPhysics-v0.zip"), "--num-segs", "2", "--out", str(prefix), *named]
        result = runner.invoke(app, args, catch_exceptions=False)
        assert result.exit_code == 0, result.output
        rows_old = list(csv.DictReader(open(prefix.with_suffix(".csv"))))
        assert [(r["train machine"], r["eval machine"]) for r in rows_old] == [("", shown), (shown, machine())]

    # Saved results travel with their data: the same segments in another folder are the same data.
    other, copy, changed = tmp_path / "other", tmp_path / "copy", tmp_path / "changed"
    for folder in (copy, changed):
        folder.mkdir()
        for f in segment_files[:2]:
            shutil.copy(f, folder)
    result = runner.invoke(app, ["compare", str(out), "--num-segs", "2", "--data", str(copy), "--out", str(other)])
    assert result.exit_code == 0, result.output
    assert list(csv.DictReader(open(other.with_suffix(".csv"))))[0]["total_cost mean"] == rows[1]["total_cost mean"]
    other.with_suffix(".csv").unlink()

    # They must cover the compared segments, with the same content; nothing is written otherwise.
    second = changed / segment_files[1].name
    second.write_text(second.read_text().replace("\n0.", "\n1.", 1))
    old_format = tmp_path / "old.json"
    old_format.write_text(json.dumps({**json.loads(out.read_text()), "data": str(segment_files[0].parent)}))
    for entry, args, message in [
        (out, ["--num-segs", "3"], "has no results for 1 of the segments"),
        (out, ["--num-segs", "2", "--data", str(changed)], f"other data: 1 of the segments differ, {second.name} first"),
        (old_format, ["--num-segs", "2"], "does not record the content of its segments"),
    ]:
        result = runner.invoke(app, ["compare", "pid", str(entry), "--out", str(other), *args])
        assert isinstance(result.exception, AGCError) and message in str(result.exception), result.output
        assert not other.with_suffix(".csv").exists()


def test_the_committed_planner_results_match_the_shared_data(tmp_path):
    saved = ROOT / "zoo_results" / "guided-mcts.json"
    prefix = tmp_path / "table"
    result = runner.invoke(app, ["compare", str(saved), "--out", str(prefix)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    row = next(csv.DictReader(open(prefix.with_suffix(".csv"))))
    assert float(row["total_cost mean"]) == pytest.approx(json.loads(saved.read_text())["mean"]["total_cost"], rel=1e-12)


def test_challenge_export_gives_the_same_costs(trained, tmp_path):
    agc = trained / "logs" / "alphagocontrol" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip"
    folder = tmp_path / "controllers"
    result = runner.invoke(app, ["export", str(agc), "--format", "challenge", "--out", str(folder)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    source = (folder / "alphagocontrol.py").read_text()
    imports = {line.split()[1] for line in source.splitlines() if line.startswith(("import ", "from "))}
    assert imports == {"numpy", "pathlib", "onnxruntime", "."}  # numpy and onnxruntime only, besides the stdlib
    assert (folder / "alphagocontrol.onnx").is_file()
    # the shipped config's env_kwargs show the learner estimated warm-up steers; the controller estimates them too
    assert (folder / "alphagocontrol_warmup.npz").is_file()

    costs = {}
    for spec in (str(agc), str(folder / "alphagocontrol.py")):
        out = tmp_path / f"{len(costs)}.json"
        result = runner.invoke(app, ["eval", spec, "--num-segs", "3", "--json", str(out)], catch_exceptions=False)
        assert result.exit_code == 0, result.output
        costs[spec] = [s["total_cost"] for s in json.loads(out.read_text())["segments"]]
    exported, original = costs[str(folder / "alphagocontrol.py")], costs[str(agc)]
    np.testing.assert_allclose(exported, original, rtol=1e-9)

    again = runner.invoke(app, ["export", str(agc), "--format", "challenge", "--out", str(folder)])
    assert again.exit_code != 0 and "already exists" in str(again.exception)


def test_continue_training_from_a_saved_model(trained, tmp_path):
    first = tmp_path / "first"  # a copy, trained elsewhere by its record
    shutil.copytree(trained / "logs" / "ppo" / "TinyPhysics-v0_1", first)
    record = first / "TinyPhysics-v0" / "args.yml"
    record.write_text(yaml.safe_dump({**yaml.safe_load(record.read_text()), "machine": "elsewhere"}))
    args = ["train", "ppo", "-n", "16", "-i", str(first / "TinyPhysics-v0.zip"), "--log-folder", str(tmp_path)]
    args += ["--eval-segs", "2", "--synthetic", "2", "-params", *TINY["PPO"]]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    before = yaml.safe_load((first / "TinyPhysics-v0" / "args.yml").read_text())
    after = yaml.safe_load((tmp_path / "ppo" / "TinyPhysics-v0_1" / "TinyPhysics-v0" / "args.yml").read_text())
    assert before["total_timesteps"] == 16 and after["total_timesteps"] == 32  # counts on from the saved steps
    assert after["model_rows"] > before["model_rows"] and after["trained_agent"].endswith("TinyPhysics-v0.zip")
    assert after["machine"] == f"elsewhere, then {machine()}"  # the record names every machine the model trained on

    missing = runner.invoke(app, ["train", "ppo", "-i", str(tmp_path / "nope.zip"), "--log-folder", str(tmp_path)])
    assert missing.exit_code != 0 and "no such saved model" in str(missing.exception)
    agc = str(trained / "logs" / "alphagocontrol" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip")
    wrong = runner.invoke(app, [*args[:5], agc, *args[6:]])
    assert wrong.exit_code != 0 and "cannot continue it as PPO" in str(wrong.exception)
    assert sorted(p.name for p in (tmp_path / "ppo").iterdir()) == ["TinyPhysics-v0_1"]  # failed runs leave nothing


def shipped(name: str) -> dict:
    """A shipped config file's TinyPhysics-v0 entry, read as YAML."""
    return yaml.safe_load((CONFIGS / f"{name}.yml").read_text())["TinyPhysics-v0"]


def test_config_and_params(tmp_path, monkeypatch):
    config = read_config("agc")
    assert config["policy"] == "ResidualPolicy" and config["n_timesteps"] > 0
    monkeypatch.chdir(tmp_path)  # the shipped configs are read from the package, not from the working folder
    assert read_config("agc") == config
    assert read_config("agc", Path("AlphaGoControl-paper")) == shipped("AlphaGoControl-paper")  # a shipped config, by name
    own = tmp_path / "mine.yml"
    own.write_text("TinyPhysics-v0:\n  n_timesteps: 7\n")
    assert read_config("agc", own) == {"n_timesteps": 7}
    with pytest.raises(AGCError, match="nope.yml: no such config file, nor a shipped config .*AlphaGoControl-paper"):
        read_config("agc", Path("nope.yml"))
    assert parse_params(["lr:0.1", "name:abc", "kw:dict(a=1)"]) == {"lr": 0.1, "name": "abc", "kw": "dict(a=1)"}
    with pytest.raises(AGCError, match="not key:value"):
        parse_params(["oops"])
    assert read_config("PPO") == shipped("PPO") != shipped("PPO-residual")  # each algorithm's own file


def test_all_real_segments_can_be_held_back(segment_files):
    data = segment_files[0].parent
    train_on, held_back = split_segments(data, len(segment_files), 3)
    assert [p.name for p in held_back] == [p.name for p in segment_files]
    assert len(train_on) == 3 and all(isinstance(s, Segment) for s in train_on)  # synthetic only
    with pytest.raises(AGCError, match="cannot hold back"):
        split_segments(data, len(segment_files), 0)


def test_plots(trained, tmp_path):
    runs = [str(trained / "logs" / algo.lower() / "TinyPhysics-v0_1") for algo in TINY]
    rows = np.load(trained / "logs" / "ppo" / "TinyPhysics-v0_1" / "model_rows.npz")
    assert rows["timesteps"].tolist() == [16] and rows["model_rows"][0] > 0
    curves = tmp_path / "curves.png"
    result = runner.invoke(
        app, ["plot", "curves", *runs, "--out", str(curves), "--level", "pid=84.85"], catch_exceptions=False
    )
    assert result.exit_code == 0, result.output
    bad = runner.invoke(app, ["plot", "curves", *runs, "--out", str(tmp_path / "bad.png"), "--level", "pid"])
    assert bad.exit_code != 0 and "LABEL=COST" in str(bad.exception) and not (tmp_path / "bad.png").exists()
    agc = str(trained / "logs" / "alphagocontrol" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip")
    traj = tmp_path / "traj.png"
    args = ["plot", "trajectories", "pid", agc, "--segment", "00001.csv", "--out", str(traj)]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    for png in (curves, traj):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_trained_planner_export_scores_as_the_search_around_the_model(trained, tmp_path):
    """``MODEL.zip --search`` as a challenge controller: the search around the policy, its prior saved beside it."""
    agc = str(trained / "logs" / "alphagocontrol" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip")
    sets = [arg for s in ["plan=3", "simulations=4", "wave=2", "horizon=2", "gauss_newton=true"] for arg in ("--set", s)]
    folder = tmp_path / "controllers"
    result = runner.invoke(app, ["export", agc, "--search", "--format", "challenge", "--out", str(folder), *sets])
    assert result.exit_code == 0, result.output
    assert (folder / "alphagocontrol_search_prior.zip").is_file() and (folder / "tinyphysics.onnx").is_file()
    costs = []
    for spec in ([str(folder / "alphagocontrol_search.py")], [agc, "--search", *sets]):
        out = tmp_path / f"{len(costs)}.json"
        result = runner.invoke(app, ["eval", *spec, "--num-segs", "1", "--json", str(out)], catch_exceptions=False)
        assert result.exit_code == 0, result.output
        costs.append([s["total_cost"] for s in json.loads(out.read_text())["segments"]])
    np.testing.assert_allclose(costs[0], costs[1], rtol=1e-9)


def test_planner_export_searches_inside_update_and_scores_as_the_batched_planner(tmp_path):
    """The planner as a challenge controller plans from update()'s arguments alone, and gets the batched planner's
    costs (which are honest: its branches hold the controller's own warm-up outputs, not the logged steers)."""
    settings = ["plan=3", "simulations=3", "wave=3", "horizon=3", "recentre=true", "smooth_cost=5"]
    sets = [arg for s in settings for arg in ("--set", s)]
    folder = tmp_path / "controllers"
    result = runner.invoke(app, ["export", "guided-mcts", "--format", "challenge", "--out", str(folder), *sets])
    assert result.exit_code == 0, result.output
    assert (folder / "tinyphysics.onnx").read_bytes() == Path(__import__("os").environ["AGC_MODEL"]).read_bytes()
    costs = {}
    for spec in (str(folder / "guided_mcts.py"), "guided-mcts"):
        out = tmp_path / f"{len(costs)}.json"
        args = ["eval", spec, "--num-segs", "2", "--json", str(out)] + (sets if spec == "guided-mcts" else [])
        result = runner.invoke(app, args, catch_exceptions=False)
        assert result.exit_code == 0, result.output
        costs[spec] = [s["total_cost"] for s in json.loads(out.read_text())["segments"]]
    np.testing.assert_allclose(costs[str(folder / "guided_mcts.py")], costs["guided-mcts"], rtol=1e-9)

    again = runner.invoke(app, ["export", "guided-mcts", "--format", "challenge", "--out", str(folder)])
    assert again.exit_code != 0 and "already exists" in str(again.exception)
    onnx = runner.invoke(app, ["export", "guided-mcts", "--out", str(tmp_path / "x.onnx")])
    assert onnx.exit_code != 0 and "--format challenge" in str(onnx.exception)


def test_env_kwargs_are_the_envs_options_and_only_a_learner_that_saves_them_takes_the_warm_up_steers():
    from sb3_agc.zoo.training import build_kwargs

    assert "env_kwargs" not in build_kwargs("AlphaGoControl", {"env_kwargs": {"warmup_steers": True}})
    with pytest.raises(AGCError, match="env_kwargs takes warmup_steers, not segment"):
        build_kwargs("AlphaGoControl", {"env_kwargs": {"segment": "00000.csv"}})
    with pytest.raises(AGCError, match="PPO does not save"):  # its .zip could not tell eval which observation it saw
        build_kwargs("PPO", {"env_kwargs": {"warmup_steers": True}})


def test_a_saved_search_is_labelled_by_how_it_differs_from_its_preset_now():
    import dataclasses

    from agc_zoo.compare import saved_label

    from sb3_agc.search import preset

    assert saved_label("guided-mcts", dataclasses.asdict(preset("guided-mcts"))) == "guided-mcts"
    changed = dataclasses.asdict(preset("guided-mcts", temperature=0.1))
    assert saved_label("guided-mcts", changed) == "guided-mcts (temperature=0.1)"
    # written before gradient_steps and handover existed, by the default of then (v8) with --set carry=4
    old = {k: v for k, v in dataclasses.asdict(preset("guided-mcts-v8", carry=4)).items() if k != "gradient_steps"}
    assert saved_label("guided-mcts", old) == "guided-mcts (handover=False, carry=4, gradient_steps=0)"
    assert saved_label("pid", None) == "pid"
