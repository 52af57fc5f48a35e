"""Bad input fuzzed with hypothesis: each case ends in one line naming what is wrong (an AGCError, which ``agc-zoo``
prints as ``agc-zoo: error: ...`` with exit status 2), or in a run that the input honestly allows, and no file that
existed before is changed or lost. The examples are bounded and derandomized, so every run tries the same ones."""

import dataclasses
import json
import string
import tempfile
import zipfile
from pathlib import Path

import pytest
import yaml
from agc_zoo.main import app
from conftest import DATA_DIR, MODEL_PATH
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_zoo_cli import TINY
from typer.testing import CliRunner

from sb3_agc.errors import AGCError
from sb3_agc.search import SearchConfig
from sb3_agc.sim.segments import COLUMNS
from sb3_agc.zoo import ALGOS
from sb3_agc.zoo.registry import hyperparameters, matches
from sb3_agc.zoo.training import RUN_TYPES, parse_value

runner = CliRunner()
SEGMENT = "00001.csv"
BASE = (DATA_DIR / SEGMENT).read_text()


def fuzz(examples: int):
    return settings(
        max_examples=examples,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


@pytest.fixture
def scratch(tmp_path):
    """A fresh folder per example (the test's tmp_path is shared by all its examples)."""
    return lambda: Path(tempfile.mkdtemp(dir=tmp_path))


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def refused(result, *names: str) -> str:
    """The run ended in one AGCError line that names one of ``names``."""
    assert isinstance(result.exception, AGCError), result.output
    message = str(result.exception)
    assert "\n" not in message and any(name in message for name in names), message
    return message


# Segment CSVs: a real segment with one thing wrong, or honestly fine (extra columns, time out of order, which the
# simulator does not read, or large but finite values).
def _table(text: str) -> list[list[str]]:
    return [line.split(",") for line in text.splitlines()]


def _text(table: list[list[str]]) -> str:
    return "".join(",".join(row) + "\n" for row in table)


def _drop(column: str) -> str:
    table = _table(BASE)
    i = table[0].index(column)
    return _text([row[:i] + row[i + 1 :] for row in table])


def _replace(row: int, column: str, value: str) -> str:
    table = _table(BASE)
    table[row + 1][table[0].index(column)] = value
    return _text(table)


def _extra(value: str) -> str:
    return _text([[*row, "extra" if i == 0 else value] for i, row in enumerate(_table(BASE))])


def _shuffle_time(order: list[int]) -> str:
    table = _table(BASE)
    times = [table[1 + i][0] for i in order]
    return _text([table[0], *([t, *row[1:]] for t, row in zip(times, table[1:], strict=False))])


ROWS = len(BASE.splitlines()) - 1
values = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "", "fast", "1e309", "1e300", "-1e300", "0x10", "1,2"]),
    st.text(max_size=6),
    st.floats().map(repr),
)
segment_texts = st.one_of(
    st.sampled_from(COLUMNS).map(_drop),
    values.map(_extra),
    st.builds(_replace, st.integers(0, ROWS - 1), st.sampled_from(COLUMNS), values),
    st.integers(0, ROWS).map(lambda n: "".join(BASE.splitlines(keepends=True)[: n + 1])),
    st.permutations(range(ROWS)).map(_shuffle_time),
    st.just(""),
)


@fuzz(25)
@given(content=st.one_of(segment_texts.map(str.encode), st.binary(max_size=300)))
def test_fuzzed_segment_files(scratch, content):
    folder = scratch()
    (folder / "data").mkdir()
    culprit = folder / "data" / SEGMENT
    culprit.write_bytes(content)
    out = folder / "out.json"
    result = runner.invoke(app, ["eval", "pid", "--data", str(folder / "data"), "--json", str(out)])
    if result.exit_code == 0:
        assert len(json.loads(out.read_text())["segments"]) == 1
    else:
        refused(result, str(culprit))
        assert not out.exists()
    assert culprit.read_bytes() == content
    assert sorted(files(folder)) == ["data/" + SEGMENT, "out.json"][: 2 if result.exit_code == 0 else 1]


# Hyperparameters of the wrong type, from -params, for every algorithm and the run's own keys.
@st.composite
def wrong_types(draw) -> tuple[str, str, str]:
    algo = draw(st.sampled_from(list(ALGOS)))
    schema = {**hyperparameters(algo), **RUN_TYPES}
    key = draw(st.sampled_from(sorted(k for k, kind in schema.items() if kind in (int, float, bool, str))))
    words = st.text(string.ascii_letters, min_size=1, max_size=6)
    token = draw(st.one_of(st.sampled_from(["true", "None", "[1, 2]", "{'a': 1}", "1.5", "3", "(1,)", "'3'"]), words))
    assume(not matches(parse_value(token), schema[key]))
    return algo, key, token


@fuzz(40)
@given(case=wrong_types())
def test_fuzzed_hyperparameter_types(scratch, case):
    algo, key, token = case
    folder = scratch()
    result = runner.invoke(app, ["train", algo, "-f", str(folder / "logs"), "-params", f"{key}:{token}"])
    assert f"{key} must be" in refused(result, key)
    assert not (folder / "logs").exists()  # refused before anything is written


@fuzz(10)
@given(
    key=st.sampled_from(["n_workers", "batch_size", "buffer_size", "episode_steps", "n_envs", "eval_freq", "n_timesteps"]),
    value=st.one_of(st.integers(max_value=0), st.sampled_from([float("nan"), float("inf"), -0.5])),
)
def test_fuzzed_counts_out_of_range(scratch, key, value):
    assume(key == "n_timesteps" or isinstance(value, int))
    folder = scratch()
    args = ["train", "agc", "-f", str(folder / "logs"), "--eval-segs", "2", "--synthetic", "2"]
    result = runner.invoke(app, [*args, "-params", *TINY["AlphaGoControl"], f"{key}:{value!r}"])
    refused(result, key)
    assert files(folder) == {}  # a run folder made for the model is removed again


# Search settings from --set: the wrong type for any field, or a count out of range.
FIELDS = {f.name: f.type for f in dataclasses.fields(SearchConfig)}
COUNTS = {"simulations": 1, "depth": 1, "hold": 1, "wave": 1, "samples": 1, "knots": 1, "horizon": 0, "plan": 0}
TOKENS = ["many", "true", "1.5", "[1]", "None", "'x'", "7"]
wrong_settings = st.tuples(st.sampled_from(sorted(FIELDS)), st.sampled_from(TOKENS)).filter(
    lambda case: not matches(parse_value(case[1]), FIELDS[case[0]])
)
low_counts = st.sampled_from(sorted(COUNTS)).flatmap(lambda k: st.tuples(st.just(k), st.integers(-5, COUNTS[k] - 1).map(str)))


@fuzz(30)
@given(case=st.one_of(wrong_settings, low_counts))
def test_fuzzed_search_settings(case):
    key, token = case
    refused(runner.invoke(app, ["eval", "guided-mcts", "--num-segs", "1", "--set", f"{key}={token}"]), key)


# Config files: not YAML, not a mapping, or naming a key the algorithm does not take; each names the file or the key.
def _config(entry) -> bytes:
    return yaml.safe_dump({"TinyPhysics-v0": entry}).encode()


PATH = "<the config's path>"
unknown_keys = st.text(string.ascii_letters + "_", min_size=1, max_size=8).filter(
    lambda k: k not in {**hyperparameters("PPO"), **RUN_TYPES}
)
configs = st.one_of(
    st.tuples(st.one_of(st.binary(max_size=120), st.text(max_size=120).map(str.encode)), st.just(PATH)),
    st.tuples(
        st.one_of(st.none(), st.integers(), st.lists(st.integers(), max_size=3), st.text(max_size=5)).map(_config),
        st.just(PATH),
    ),
    st.builds(
        lambda key, value: (_config({"n_timesteps": 16, key: value}), key), unknown_keys, st.integers() | st.text(max_size=4)
    ),
)


@fuzz(30)
@given(case=configs)
def test_fuzzed_config_files(scratch, case):
    content, culprit = case
    folder = scratch()
    conf = folder / "conf.yml"
    conf.write_bytes(content)
    result = runner.invoke(app, ["train", "PPO", "-c", str(conf), "-f", str(folder / "logs")])
    refused(result, str(conf) if culprit == PATH else culprit)
    assert files(folder) == {"conf.yml": content}


# Saved models: cut short, with bytes changed, or another program's zip; evaluated or continued.
@pytest.fixture(scope="module")
def saved_model(tmp_path_factory) -> bytes:
    from stable_baselines3 import PPO

    from sb3_agc.envs import TinyPhysicsVecEnv
    from sb3_agc.sim.synthetic import synthetic_segments

    path = tmp_path_factory.mktemp("model") / "model.zip"
    PPO("MlpPolicy", TinyPhysicsVecEnv(2, model=MODEL_PATH, segments=synthetic_segments(1)), n_steps=8, batch_size=16).save(
        path
    )
    return path.read_bytes()


def _foreign_zip(members: dict[str, bytes]) -> bytes:
    with tempfile.TemporaryFile() as f:
        with zipfile.ZipFile(f, "w") as z:
            for name, data in members.items():
                z.writestr(name or "x", data)
        f.seek(0)
        return f.read()


def _flip(data: bytes, positions: list[int]) -> bytes:
    out = bytearray(data)
    for p in positions:
        out[p % len(out)] ^= 0xFF
    return bytes(out)


@fuzz(20)
@given(
    damage=st.one_of(
        st.integers(0, 10**6).map(lambda n: ("cut", n)),
        st.lists(st.integers(0, 10**6), min_size=1, max_size=4).map(lambda p: ("flip", p)),
        st.dictionaries(st.text(max_size=12), st.binary(max_size=40), max_size=3).map(lambda m: ("foreign", m)),
    ),
    command=st.sampled_from(["eval", "train"]),
)
def test_fuzzed_model_files(scratch, saved_model, damage, command):
    kind, how = damage
    content = {"cut": lambda: saved_model[: how % len(saved_model)], "flip": lambda: _flip(saved_model, how)}
    content = content.get(kind, lambda: _foreign_zip(how))()
    folder = scratch()
    model = folder / "ppo" / "model.zip"
    model.parent.mkdir()
    model.write_bytes(content)
    if command == "eval":
        args = ["eval", str(model), "--num-segs", "1"]
    else:
        args = [
            "train",
            "ppo",
            "-i",
            str(model),
            "-n",
            "16",
            "-f",
            str(folder / "logs"),
            "--eval-segs",
            "2",
            "--synthetic",
            "2",
        ]
        args += ["-params", *TINY["PPO"]]
    result = runner.invoke(app, args)
    if result.exit_code != 0 or kind != "flip":  # changed bytes may fall where nothing reads them
        refused(result, str(model))
        assert sorted(files(folder)) == ["ppo/model.zip"]
    assert model.read_bytes() == content


# A --jsonl file cut anywhere, or with a line of garbage: --resume continues it or refuses it as it was.
@pytest.fixture(scope="module")
def results_log(tmp_path_factory) -> tuple[bytes, list]:
    path = tmp_path_factory.mktemp("log") / "log.jsonl"
    result = runner.invoke(app, ["eval", "pid", "--num-segs", "3", "--batch-size", "1", "--jsonl", str(path)])
    assert result.exit_code == 0, result.output
    return path.read_bytes(), [json.loads(line) for line in path.read_text().splitlines()[1:]]


@fuzz(15)
@given(cut=st.integers(0, 10**5), garbage=st.one_of(st.none(), st.binary(min_size=1, max_size=20)))
def test_fuzzed_results_logs(scratch, results_log, cut, garbage):
    whole, expected = results_log
    cut %= len(whole) + 1
    content = whole[:cut] + (garbage + b"\n" + whole[cut:] if garbage is not None else b"")
    log = scratch() / "log.jsonl"
    log.write_bytes(content)
    result = runner.invoke(app, ["eval", "pid", "--num-segs", "3", "--batch-size", "1", "--jsonl", str(log), "--resume"])
    if result.exit_code == 0:
        records = [json.loads(line) for line in log.read_text().splitlines()[1:]]
        assert sorted(records, key=lambda r: r["name"]) == expected  # every segment once, each as an unbroken run gives it
    else:
        refused(result, str(log))
        assert log.read_bytes() == content


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["train", "AlphaGoControl", "-params", "n_workers:abc"], "n_workers must be an integer, not 'abc'"),
        (["train", "PPO", "-params", "learning_rate:fast"], "learning_rate must be a number or a schedule"),
        (["train", "SAC", "-params", "seed:3"], "unknown hyperparameter(s) for SAC: seed (the seed is --seed)"),
        (["eval", "guided-mcts", "--set", "simulations=many"], "simulations must be an integer, not 'many'"),
    ],
)
def test_the_listed_bad_commands(tmp_path, args, words):
    assert words in refused(runner.invoke(app, [*args, "-f", str(tmp_path)] if args[0] == "train" else args), words)
    assert not list(tmp_path.iterdir())


def test_a_lone_segment_too_short_to_evaluate_is_named_as_such(tmp_path):
    (tmp_path / "data").mkdir()
    short = tmp_path / "data" / SEGMENT
    short.write_text("".join(BASE.splitlines(keepends=True)[:51]))
    result = runner.invoke(app, ["train", "agc", "--data", str(tmp_path / "data"), "-f", str(tmp_path / "logs")])
    assert "50 rows, a segment needs at least" in refused(result, str(short))
