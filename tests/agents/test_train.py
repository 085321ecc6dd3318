"""irw-train: smoke run in a subprocess, artifacts, config errors (exit 2, no folder), --force, --resume,
SIGTERM / Ctrl-C saving a resumable model without a traceback."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
import yaml

from agents import sb3io, train
from tests.agents.conftest import REPO, SMOKE_CONFIG


def test_smoke_run_leaves_its_artifacts(smoke_run: Path):
    for f in ("model.zip", "config.yaml", "args.yaml", "command.txt", "train_info.json"):
        assert (smoke_run / f).is_file(), f
    cfg = yaml.safe_load((smoke_run / "config.yaml").read_text())
    assert cfg["algo"] == "ppo" and cfg["seed"] == 3 and cfg["n_envs"] == 2
    assert cfg["env_kwargs"]["action_mode"] == "torque"  # env-id section merged over default
    args = yaml.safe_load((smoke_run / "args.yaml").read_text())
    assert args["total_timesteps"] == 256 and args["seed"] == 3
    assert "irw-train" in (smoke_run / "command.txt").read_text()
    info = json.loads((smoke_run / "train_info.json").read_text())
    assert info["status"] == "finished" and info["num_timesteps"] >= 256
    ckpts = list((smoke_run / "checkpoints").glob("rl_model_*_steps.zip"))
    assert ckpts and list((smoke_run / "tb").rglob("events.out.tfevents*"))
    # every saved policy is self-contained: config and statistics inside the zip
    for z in [smoke_run / "model.zip", *ckpts]:
        names = zipfile.ZipFile(z).namelist()
        assert sb3io.MEMBER_CONFIG in names and sb3io.MEMBER_VECNORMALIZE in names, z
    assert not list(smoke_run.rglob("*.partial*"))


@pytest.mark.parametrize("name", sorted(p.stem for p in (REPO / "configs" / "train").glob("*.yaml")))
def test_shipped_configs_resolve(name):
    cfg = train.load_config(REPO / "configs" / "train" / f"{name}.yaml")
    assert cfg["algo"] in ("ppo", "sac")
    assert cfg["env_kwargs"]["action_mode"] in ("torque", "stiffness")
    train.check_env_kwargs(train.DEFAULT_ENV_ID, cfg["env_kwargs"])
    assert train.load_config(name) == cfg  # a packaged config by name


@pytest.mark.parametrize("patch, needle", [
    ({"default": {"algo": "ppo", "learning_rat": 1}}, "learning_rat"),
    ({"default": {"algo": "ppo", "hyperparams": {"n_stepz": 8}}}, "n_stepz"),
    ({"default": {"algo": "dqn2"}}, "algo"),
    ({"default": {"algo": "ppo", "env_kwargs": {"action_mod": "torque"}}}, "action_mod"),
    ({"default": {"algo": "ppo", "env_kwargs": {"action_mode": "force"}}}, "action_mode"),
    ({"default": {"algo": "ppo", "normalize": {"norm_obz": True}}}, "norm_obz"),
    ({"default": {"algo": "ppo", "hyperparams": {"learning_rate": "fast"}}}, "hyperparams.learning_rate must be a number in (0, 1]"),
    ({"default": {"algo": "ppo", "hyperparams": {"n_steps": -5}}}, "hyperparams.n_steps must be an integer in [1, 1e+08]"),
    ({"default": {"algo": "ppo", "hyperparams": {"gamma": 1.5}}}, "hyperparams.gamma"),
    ({"default": {"algo": "ppo", "hyperparams": {"batch_size": 1}}}, "hyperparams.batch_size"),
    ({"default": {"algo": "ppo", "hyperparams": {"normalize_advantage": "yes"}}}, "true or false"),
    ({"default": {"algo": "sac", "hyperparams": {"ent_coef": "lots"}}}, "'auto_<number>'"),
    ({"default": {"algo": "sac", "hyperparams": {"train_freq": [4, "hour"]}}}, "hyperparams.train_freq"),
    ({"default": {"algo": "ppo", "policy": "TransformerPolicy"}}, "policy must be one of"),
    ({"default": {"algo": "ppo", "policy_kwargs": {"net_arch": "big"}}}, "rejected by ppo"),
    ({"default": {"algo": "ppo", "vec_env": "threads"}}, "vec_env must be one of ['vector', 'subproc', 'dummy']"),
    ({"default": {"algo": "ppo", "num_threads": 0}}, "num_threads must be an integer in [1, 256]"),
    ({"default": {"algo": "ppo", "validation": {"every": 5}}}, "validation must be null or a mapping with every_steps"),
    ({"default": {"algo": "ppo", "validation": {"every_steps": 0}}}, "validation.every_steps must be an integer"),
    ({"default": {"algo": "ppo", "validation": {"every_steps": 10, "scenarios": 0}}}, "validation.scenarios"),
    ({"default": {"algo": "ppo", "residual_curves_only": "yes", "residual_base": "feedback"}},
     "residual_curves_only must be true or false"),
    ({"default": {"algo": "ppo", "residual_curves_only": True}},
     "residual_curves_only / residual_flange_fade_m / residual_flange_ramp_m / residual_flange_lock need"),
    ({"default": {"algo": "ppo", "residual_flange_fade_m": [0.005, 0.003], "residual_base": "feedback"}},
     "residual_flange_fade_m must be null or [y0, y1]"),
    ({"default": {"algo": "ppo", "residual_flange_fade_m": [0.002, 0.004]}},
     "residual_flange_lock need a residual_base"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True}}, "residual_flange_lock need a residual_base"),
    ({"default": {"algo": "ppo", "residual_flange_lock": "on", "residual_base": "feedback"}},
     "residual_flange_lock must be true or false"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True, "residual_flange_ramp_m": [0.0045, 0.0055],
                  "residual_base": "feedback"}}, "residual_flange_ramp_m and residual_flange_lock exclude each other"),
    ({"default": {"algo": "ppo", "residual_flange_ramp_m": [0.004, 0.002], "residual_base": "feedback"}},
     "residual_flange_ramp_m must be null or [y0, y1]"),
    ({"default": {"algo": "ppo", "residual_flange_lock_alpha_mrad": 5.0, "residual_base": "feedback"}},
     "residual_flange_lock_alpha_mrad needs residual_flange_lock: true"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True, "residual_flange_lock_alpha_mrad": 80.0,
                  "residual_base": "feedback"}}, "residual_flange_lock_alpha_mrad must be null or a number in (0, 50] mrad"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True, "residual_flange_lock_alpha_mrad": "5 mrad",
                  "residual_base": "feedback"}}, "residual_flange_lock_alpha_mrad must be null or a number"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True, "residual_flange_lock_alpha_mrad": 5.0,
                  "residual_base": "classical"}}, "residual_flange_lock_alpha_mrad needs a feedback controller"),
    ({"default": {"algo": "ppo", "residual_flange_lock": True, "residual_flange_lock_alpha_mrad": 5.0,
                  "residual_flange_lock_alpha_max_mrad": 4.0, "residual_base": "feedback"}},
     "residual_flange_lock_alpha_max_mrad needs residual_flange_lock_alpha_mrad below it"),
    ({"default": {"algo": "ppo", "residual_flange_ramp_m": [0.002, 0.004], "residual_flange_fade_m": [0.002, 0.004],
                  "residual_base": "feedback"}}, "exclude each other"),
    ({"default": {"algo": "ppo", "residual_penalty": -0.1, "residual_base": "feedback"}},
     "residual_penalty must be a number in [0, 100]"),
    ({"default": {"algo": "ppo", "residual_penalty": 0.05}}, "residual_penalty needs a residual_base"),
    ({"default": {"algo": "ppo", "residual_base": "feedback", "residual_setpoint_rad": 0.2}},
     "residual_setpoint_rad must be null or a number in (0, 0.05] rad"),
    ({"default": {"algo": "ppo", "residual_base": "feedback", "residual_setpoint_rad": "20 mrad"}},
     "residual_setpoint_rad must be null or a number"),
    ({"default": {"algo": "ppo", "residual_setpoint_rad": 0.02}}, "residual_setpoint_rad needs a residual_base"),
    ({"default": {"algo": "ppo", "residual_base": "feedback", "residual_setpoint_rad": 0.02, "action_scale": 0.2}},
     "residual_setpoint_rad takes no action_offset / action_scale"),
    ({"default": {"algo": "ppo", "residual_base": "classical", "residual_setpoint_rad": 0.02}},
     "residual_setpoint_rad needs a feedback controller as residual_base"),
    ({"default": {"algo": "ppo", "residual_base": "feedback", "residual_hold_steps": 0}},
     "residual_hold_steps must be an integer in [1, 500]"),
    ({"default": {"algo": "ppo", "residual_hold_steps": 25}}, "residual_hold_steps needs a residual_base"),
    ({"default": {"algo": "ppo", "reward_baseline": "learned_torque"}}, "reward_baseline must be null or one of"),
    ({"default": {"algo": "ppo", "reward_baseline": "feedback_stiffness"}},
     "reward_baseline 'feedback_stiffness' needs env_kwargs.action_mode = 'stiffness', the training env has 'torque'"),
])
def test_bad_config_exits_2_before_any_folder(tmp_path, capsys, patch, needle):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump(patch))
    rc = train.main(["--config", str(cfg), "--log-folder", str(tmp_path / "logs"), "--no-progress-bar"])
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and "error" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "logs").exists()  # no half-made run folder that blocks the rerun


def test_missing_config_and_resume_exit_2(tmp_path, capsys):
    assert train.main(["--config", str(tmp_path / "nope.yaml")]) == 2
    assert "not found" in capsys.readouterr().err
    cfg = tmp_path / "c.yaml"
    cfg.write_text(SMOKE_CONFIG)
    assert train.main(["--config", str(cfg), "--resume", str(tmp_path / "none.zip"), "--log-folder", str(tmp_path)]) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.parametrize("run_name", ["..", ".", "../escaped", "a/../../b", "/tmp/abs"])
def test_run_name_escaping_the_log_folder_exits_2(tmp_path, capsys, run_name):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(SMOKE_CONFIG)
    logs = tmp_path / "logs"
    logs.mkdir()
    (tmp_path / "precious.txt").write_text("x")
    rc = train.main(["--config", str(cfg), "--log-folder", str(logs), "--run-name", run_name, "--force"])
    assert rc == 2 and "--run-name" in capsys.readouterr().err
    assert (tmp_path / "precious.txt").is_file() and sorted(os.listdir(tmp_path)) == ["c.yaml", "logs", "precious.txt"]


def test_existing_run_folder_needs_force(smoke_run: Path, capsys):
    cfg = smoke_run / "config.yaml"
    mtime = (smoke_run / "model.zip").stat().st_mtime
    src = smoke_run.parent.parent / "smoke.yaml"
    rc = train.main(["--config", str(src), "--log-folder", str(smoke_run.parent), "--run-name", "smoke"])
    assert rc == 2 and "--force" in capsys.readouterr().err
    assert (smoke_run / "model.zip").stat().st_mtime == mtime and cfg.is_file()


def test_resume_and_force_replaces_only_its_files(smoke_run: Path, tmp_path):
    src = smoke_run.parent.parent / "smoke.yaml"
    ckpt = sorted((smoke_run / "checkpoints").glob("rl_model_*_steps.zip"))[-1]
    out = tmp_path / "logs"
    argv = ["--config", str(src), "--log-folder", str(out), "--run-name", "resumed", "--n-envs", "1",
            "--total-timesteps", "64", "--resume", str(ckpt), "--no-progress-bar"]
    assert train.main(argv) == 0
    info = json.loads((out / "resumed" / "train_info.json").read_text())
    assert info["resumed_from"] == str(ckpt) and info["num_timesteps"] > 64  # continued the step count
    (out / "resumed" / "marker").write_text("x")  # not irw-train's: --force keeps it
    assert train.main(argv + ["--force"]) == 0
    assert (out / "resumed" / "marker").read_text() == "x"
    assert not (out / "resumed" / ".previous-run").exists()
    assert json.loads((out / "resumed" / "train_info.json").read_text())["status"] == "finished"


def test_failed_forced_run_restores_the_earlier_run(smoke_run: Path, tmp_path, monkeypatch):
    src = smoke_run.parent.parent / "smoke.yaml"
    out = tmp_path / "logs"
    argv = ["--config", str(src), "--log-folder", str(out), "--run-name", "r", "--n-envs", "1",
            "--total-timesteps", "64", "--no-progress-bar"]
    assert train.main(argv) == 0
    before = (out / "r" / "model.zip").read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(train, "_write_run_files", boom)
    with pytest.raises(RuntimeError):
        train.main(argv + ["--force"])
    assert (out / "r" / "model.zip").read_bytes() == before
    assert (out / "r" / "train_info.json").is_file() and not (out / "r" / ".previous-run").exists()


LONG_CONFIG = SMOKE_CONFIG.replace("total_timesteps: 128", "total_timesteps: 1000000").replace(
    "checkpoint_freq: 64", "checkpoint_freq: 0")


def _start_training(tmp_path: Path, n_envs: int, config: str = LONG_CONFIG) -> tuple[subprocess.Popen, Path]:
    cfg = tmp_path / "long.yaml"
    cfg.write_text(config)
    run = tmp_path / "logs" / "long"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "agents.train", "--config", str(cfg), "--log-folder",
                             str(tmp_path / "logs"), "--run-name", "long", "--n-envs", str(n_envs), "--no-progress-bar"],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline and not list((run / "tb").rglob("events.out.tfevents*")):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.5)
    time.sleep(3.0)  # well inside learn()
    assert proc.poll() is None
    return proc, run


@pytest.mark.parametrize("how", ["sigterm", "ctrl_c_subproc", "ctrl_c_vector"])
def test_interrupt_saves_a_resumable_model_without_traceback(tmp_path, how):
    config = LONG_CONFIG.replace("vec_env: subproc", "vec_env: vector") if how == "ctrl_c_vector" else LONG_CONFIG
    proc, run = _start_training(tmp_path, n_envs=1 if how == "sigterm" else 2, config=config)
    if how == "sigterm":
        proc.send_signal(signal.SIGTERM)  # e.g. a batch system's stop
        want = 128 + signal.SIGTERM
    else:
        os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group, workers too
        want = 128 + signal.SIGINT
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == want, out + err
    assert "Traceback" not in err and "EOFError" not in err, err
    info = json.loads((run / "train_info.json").read_text())
    assert info["status"] == "interrupted" and info["num_timesteps"] > 0
    pf = sb3io.read_policy_file(run / "model.zip")
    assert pf.sources == {"config": "embedded", "normalization": "embedded"}
    # resumable: --resume continues from it
    cfg = tmp_path / "long.yaml"
    rc = train.main(["--config", str(cfg), "--log-folder", str(tmp_path / "logs"), "--run-name", "again",
                     "--n-envs", "1", "--total-timesteps", "32", "--resume", str(run / "model.zip"),
                     "--no-progress-bar"])
    assert rc == 0
    again = json.loads((tmp_path / "logs" / "again" / "train_info.json").read_text())
    assert again["num_timesteps"] > info["num_timesteps"]


def test_missing_train_extra_is_one_line(tmp_path):
    """Without SB3 installed irw-train says which extra to install (simulated by hiding the module)."""
    code = ("import sys; sys.modules['stable_baselines3'] = None\n"
            "from agents import train\n"
            f"raise SystemExit(train.main(['--config', {str(REPO / 'configs/train/ppo_torque.yaml')!r}]))")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip() == ("irw-train: error: irw-train needs the 'train' extra (stable_baselines3 is not "
                                "installed): pip install \"irw_gym[train]\"")


def test_older_training_config_reads_passive_spring_as_coupling(tmp_path, capsys):
    """An older YAML's env_kwargs.passive_spring is read as coupling (the same env, no
    DeprecationWarning); disagreeing with an explicit coupling it exits 2 naming both."""
    import warnings

    for flag, coupling in ((True, "coupled_eq7"), (False, "single_axle")):
        cfg = tmp_path / f"old_{flag}.yaml"
        cfg.write_text(yaml.safe_dump({"default": {"algo": "ppo", "env_kwargs": {
            "action_mode": "torque", "passive_spring": flag, "observation_mode": "sensors"}}}))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ek = train.load_config(cfg)["env_kwargs"]
            train.check_env_kwargs(train.DEFAULT_ENV_ID, ek)
        assert ek == {"action_mode": "torque", "coupling": coupling, "observation_mode": "sensors"}
    bad = tmp_path / "clash.yaml"
    bad.write_text(yaml.safe_dump({"default": {"algo": "ppo", "env_kwargs": {"passive_spring": True,
                                                                             "coupling": "two_axle"}}}))
    assert train.main(["--config", str(bad), "--log-folder", str(tmp_path / "logs")]) == 2
    err = capsys.readouterr().err
    assert "passive_spring" in err and "two_axle" in err and not (tmp_path / "logs").exists()


VECTOR_CONFIG = SMOKE_CONFIG.replace("  vec_env: subproc\n", "")  # the default: the env's own vector env


def test_vector_env_is_the_default_trains_and_resumes(tmp_path):
    """irw-train in a subprocess with the default vec_env (the env's own vector env, SB3VecEnv):
    its artifacts, one monitor file per env, VecNormalize statistics in the policy; then
    --resume continues the step count with those statistics."""
    from tests.agents.conftest import run_cli

    cfg = tmp_path / "vector.yaml"
    cfg.write_text(VECTOR_CONFIG)
    logs = tmp_path / "logs"
    p = run_cli("agents.train", "--config", str(cfg), "--total-timesteps", "256", "--log-folder", str(logs),
                "--run-name", "v", "--n-envs", "2", "--no-progress-bar")
    assert p.returncode == 0, p.stdout + p.stderr
    run = logs / "v"
    assert yaml.safe_load((run / "config.yaml").read_text())["vec_env"] == "vector"
    assert sorted(f.name for f in (run / "monitor").iterdir()) == ["0.monitor.csv", "1.monitor.csv"]
    info = json.loads((run / "train_info.json").read_text())
    assert info["status"] == "finished" and info["num_timesteps"] >= 256
    pf = sb3io.read_policy_file(run / "model.zip")
    assert pf.normalization is not None and pf.sources["normalization"] == "embedded"
    p = run_cli("agents.train", "--config", str(cfg), "--total-timesteps", "128", "--log-folder", str(logs),
                "--run-name", "v2", "--n-envs", "2", "--resume", str(run / "model.zip"), "--no-progress-bar")
    assert p.returncode == 0, p.stdout + p.stderr
    again = json.loads((logs / "v2" / "train_info.json").read_text())
    assert again["resumed_from"] == str(run / "model.zip") and again["num_timesteps"] >= info["num_timesteps"] + 128


def test_vector_and_dummy_vec_envs_train_the_same_policy(tmp_path):
    """The three vec_env choices give the same transitions: PPO with VecNormalize and a residual
    base learns the same weights and statistics on 'vector' as on 'dummy'."""
    cfg = yaml.safe_load(VECTOR_CONFIG)
    cfg["default"].update(residual_base="classical", action_scale=0.2)
    models = {}
    for how in ("vector", "dummy"):
        cfg["default"]["vec_env"] = how
        path = tmp_path / f"{how}.yaml"
        path.write_text(yaml.safe_dump(cfg))
        assert train.main(["--config", str(path), "--total-timesteps", "128", "--log-folder", str(tmp_path / "logs"),
                           "--run-name", how, "--n-envs", "2", "--no-progress-bar"]) == 0
        models[how] = sb3io.read_policy_file(tmp_path / "logs" / how / "model.zip")
    import torch

    weights = {k: torch.load(io.BytesIO(zipfile.ZipFile(tmp_path / "logs" / k / "model.zip").read("policy.pth")),
                             weights_only=True) for k in models}
    assert weights["vector"].keys() == weights["dummy"].keys()
    for name in weights["vector"]:
        assert torch.equal(weights["vector"][name], weights["dummy"][name]), name
    assert models["vector"].normalization == models["dummy"].normalization


def test_validation_section_writes_the_learning_curve(tmp_path, monkeypatch):
    """A config's validation section: the policy is run as irw-eval runs it on the validation
    scenarios at the start, every every_steps and at the end, one JSON line each."""
    from agents import validation
    from irw_gym.envs.scenarios import resolve_scenario

    short = resolve_scenario("paper_curve_short")
    monkeypatch.setattr(validation, "validation_scenarios", lambda n: [short.replace(name=f"v{i}") for i in range(n)])
    doc = yaml.safe_load(SMOKE_CONFIG)
    doc["default"].update(vec_env="vector", checkpoint_freq=0, validation={"every_steps": 128, "scenarios": 2})
    cfg = tmp_path / "v.yaml"
    cfg.write_text(yaml.safe_dump(doc))
    rc = train.main(["--config", str(cfg), "--total-timesteps", "256", "--log-folder", str(tmp_path / "logs"),
                     "--run-name", "v", "--no-progress-bar"])
    assert rc == 0
    lines = [json.loads(x) for x in (tmp_path / "logs" / "v" / "validation.jsonl").read_text().splitlines()]
    assert [d["timesteps"] for d in lines] == [0, 128, 256]
    for d in lines:
        assert [r["scenario"] for r in d["scenarios"]] == ["v0", "v1"]
        # the same scenario twice, the same deterministic policy: the same totals
        assert d["scenarios"][0]["wear_number_total_N"] == d["scenarios"][1]["wear_number_total_N"] > 0
        assert d["score_mean"] == pytest.approx(d["scenarios"][0]["score"])
    assert lines[0]["train_episode_reward_mean"] is None and lines[-1]["wall_s"] >= 0


def test_reward_baseline_runs_under_the_residual_and_a_zero_residual_earns_nothing():
    """irw-train's wrappers with ``reward_baseline: feedback`` over the ``feedback`` base: the twin is
    innermost, so the residual policy's zero action is the baseline's own run and every decision's
    reward (a sum over the held env steps) is exactly 0."""
    import gymnasium as gym

    from agents.controllers import BaselineRewardWrapper, ResidualWrapper

    cfg = {"residual_base": "feedback", "residual_curves_only": True, "residual_setpoint_rad": 0.02,
           "residual_hold_steps": 5, "reward_baseline": "feedback"}
    env = train.wrap_env(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short"), residual_base="feedback",
                         residual=train.residual_options(cfg))
    assert isinstance(env, ResidualWrapper) and isinstance(env.env, BaselineRewardWrapper)
    env.reset(seed=0)
    rewards = [env.step([0.0, 0.0])[1] for _ in range(40)]
    assert rewards == [0.0] * 40
