"""Shared fixtures of the agents tests: one tiny training run (subprocess) reused by the others."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SMOKE_CONFIG = textwrap.dedent("""
    # tiny PPO config for the smoke tests
    default:
      algo: ppo
      n_envs: 2
      vec_env: subproc
      total_timesteps: 128
      seed: 3
      checkpoint_freq: 64
      normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
      policy_kwargs: {net_arch: [16, 16], activation_fn: tanh, log_std_init: -1.0}
      hyperparams: {n_steps: 64, batch_size: 64, n_epochs: 1, gamma: 0.98, learning_rate: 0.0003}
    irw_gym/CoupledBogie-v0:
      env_kwargs: {scenario: paper_curve_short, action_mode: torque, coupling: coupled_eq7}
""")


def load_script(name: str):
    """The module of ``scripts/<name>.py`` (the scripts are not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, REPO / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_cli(module: str, *args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, "-m", module, *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory) -> Path:
    """A few hundred steps of PPO in a subprocess (2 SubprocVecEnv workers); returns the run folder.

    Trained once per test session: under pytest-xdist the first worker that needs it trains it
    in the session's shared temp folder while holding a file lock, the others wait for the lock
    and reuse the run (pytest-xdist's recipe for a session fixture made once). Tests only read it."""
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "smoke_train"
    run = root / "logs" / "smoke"
    with FileLock(f"{root}.lock"):
        if not (run / "train_info.json").is_file():
            shutil.rmtree(root, ignore_errors=True)  # a worker's failed attempt: train afresh
            root.mkdir()
            cfg = root / "smoke.yaml"
            cfg.write_text(SMOKE_CONFIG)
            proc = run_cli("agents.train", "--config", str(cfg), "--total-timesteps", "256", "--log-folder",
                           str(root / "logs"), "--run-name", "smoke", "--seed", "3", "--n-envs", "2",
                           "--no-progress-bar")
            assert proc.returncode == 0, proc.stdout + proc.stderr
    return run
