"""The package face: sb3-contrib-style imports that load lazily, the env id beside its env, and the shipped configs."""

import ast
import subprocess
import sys

import gymnasium as gym
import pytest
from conftest import ROOT

import sb3_agc
from sb3_agc.zoo.registry import ALGOS
from sb3_agc.zoo.training import CONFIGS, shipped_configs


def test_imports_as_sb3_contrib_has_them():
    from sb3_agc import AlphaGoControl, AlphaZeroControl, ResidualPolicy, TinyPhysicsVecEnv
    from sb3_agc.algos.alphago_control.policies import ResidualPolicy as Residual
    from sb3_agc.envs.vec_env import TinyPhysicsVecEnv as VecEnv

    assert (AlphaGoControl, AlphaZeroControl) == (ALGOS["AlphaGoControl"], ALGOS["AlphaZeroControl"])
    assert ResidualPolicy is Residual and TinyPhysicsVecEnv is VecEnv
    assert {"AlphaGoControl", "AlphaZeroControl", "ResidualPolicy", "TinyPhysicsVecEnv"} <= set(sb3_agc.__all__)
    assert all(getattr(sb3_agc, name) is not None for name in sb3_agc.__all__)
    with pytest.raises(AttributeError, match="has no attribute 'PPO'"):
        sb3_agc.PPO  # noqa: B018


def test_importing_the_package_registers_the_env_and_loads_nothing_heavy():
    code = "import sys, gymnasium, sb3_agc; print(sb3_agc.ENV_ID in gymnasium.registry, *sorted(sys.modules))"
    registered, *modules = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert registered == "True" and sb3_agc.ENV_ID in gym.registry
    heavy = {"torch", "onnxruntime", "stable_baselines3", "sb3_agc.envs.env", "sb3_agc.algos"}
    assert heavy.isdisjoint(modules)


def test_no_module_imports_from_the_package_face():
    """Only the package's own __init__ may; ENV_ID lives in sb3_agc.envs, beside the env it names."""
    offenders = []
    for path in (ROOT / "sb3_agc").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "sb3_agc" and path != ROOT / "sb3_agc" / "__init__.py":
                offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []


def test_configs_ship_in_the_package_and_the_top_level_folder_is_them():
    residual = {f"{algo}-residual" for algo in ("PPO", "SAC", "TD3")}  # the baselines with the PID head start
    assert {*ALGOS, "AlphaGoControl-paper", "AlphaGoControl-full", *residual} == set(shipped_configs())  # and each default
    assert (ROOT / "configs").resolve() == (ROOT / "sb3_agc" / "configs").resolve() == CONFIGS
