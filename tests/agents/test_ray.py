"""Ray: irw-eval --backend ray gives exactly the in-process results (and the same error rows);
irw-sweep runs irw-train trials on Ray Tune (grid and Optuna), is resumable, refuses bad input
before anything runs, and --force replaces only its own files; no Ray process outlives the tests.

One small local Ray cluster (2 CPUs, 150 MB object store) is shared by the module; the tests
are one xdist group, so they run in one worker (pyproject: ``--dist loadgroup``)."""

from __future__ import annotations

import csv
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from agents import evaluate, sweep
from tests.agents.conftest import REPO

pytestmark = pytest.mark.xdist_group("ray")

BASE_CONFIG = textwrap.dedent("""
    # tiny PPO config for the sweep tests: 10 Hz control, so an episode of paper_curve_short is 96 steps
    default:
      algo: ppo
      n_envs: 1
      vec_env: dummy
      total_timesteps: 128
      normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
      policy_kwargs: {net_arch: [16, 16], activation_fn: tanh, log_std_init: -1.0}
      hyperparams: {n_steps: 64, batch_size: 64, n_epochs: 1, gamma: 0.98, learning_rate: 0.0003}
    irw_gym/CoupledBogie-v0:
      env_kwargs: {scenario: paper_curve_short, action_mode: torque, coupling: coupled_eq7, control_frequency_hz: 10.0}
""")
MARK = "IRW_RAY_TEST_MARK"


def _marked_processes(token: str) -> dict[int, str]:
    """The processes (pid -> command line) other than this one whose environment carries ``token``:
    everything started from this module (Ray's processes, the CLIs, their irw-train runs)
    inherits it, processes of other jobs on the machine do not."""
    found = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if f"{MARK}={token}".encode() not in (d / "environ").read_bytes().split(b"\0"):
                continue
            found[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
    return found


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray cluster for the module; afterwards no process started by the tests is left."""
    import ray

    token = f"{os.getpid()}-{time.time_ns()}"
    os.environ[MARK] = token
    # log_to_driver off: Ray forwards its workers' log lines to this process's stderr whenever
    # they arrive, i.e. also during a later test that asserts irw-sweep's stderr is one line.
    # No test reads worker output through the driver (trials are checked by their files).
    ray.init(num_cpus=2, object_store_memory=150 * 1024**2, include_dashboard=False, logging_level=logging.ERROR,
             log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()
        deadline = time.time() + 30.0
        while _marked_processes(token) and time.time() < deadline:
            time.sleep(0.5)
        left = _marked_processes(token)
        os.environ.pop(MARK, None)
        assert not left, f"processes left running: {left}"


def _env() -> dict:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def _results(path: Path) -> list[dict]:
    """The JSON results without the wall times (the only field that may differ)."""
    rows = json.loads(path.read_text())["results"]
    for r in rows:
        r.pop("wall_time_s", None)
    return rows


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ------------------------------------------------------------------------------ irw-eval ---
def test_ray_backend_gives_exactly_the_in_process_results(ray_cluster, tmp_path):
    """The tiny suite on both backends: a new local Ray (a CLI in its own process) and the
    running cluster of --address give the same JSON numbers as the in-process run."""
    base = ["--suite", "tiny", "--controllers", "coupled_eq7,classical", "--no-progress", "--no-plots"]
    assert evaluate.main(base + ["--workers", "1", "--json", str(tmp_path / "local.json")]) == 0
    local = _results(tmp_path / "local.json")
    assert len(local) == 2 and all("error" not in r for r in local)
    for name, extra in (("own", []), ("cluster", ["--address", ray_cluster])):
        p = subprocess.run([sys.executable, "-m", "agents.evaluate", *base, "--backend", "ray", *extra,
                            "--json", str(tmp_path / f"{name}.json")], cwd=REPO, env=_env(), capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stdout + p.stderr
        assert "on Ray (2 CPUs)" in p.stdout
        doc = json.loads((tmp_path / f"{name}.json").read_text())
        assert doc["backend"] == "ray"
        assert _results(tmp_path / f"{name}.json") == local, name


class _KillsItsWorker:
    """A controller argument that ends the process unpickling it (a Ray worker that dies)."""

    def __reduce__(self):
        return (os._exit, (3,))


def test_failed_runs_give_the_same_error_rows_on_both_backends(ray_cluster):
    from irw_gym.envs.scenarios import NAMED_SCENARIOS

    scenarios = [NAMED_SCENARIOS["paper_curve_short"], NAMED_SCENARIOS["paper_tangent"]]
    ctrls = ["no_such_controller", "k_psi=-5"]
    local = evaluate.run_suite(scenarios, ctrls, workers=1, progress=False)
    on_ray = evaluate.run_suite(scenarios, ctrls, progress=False, backend="ray")
    assert on_ray == local
    assert [(r["scenario"], r["controller"]) for r in local] == [(s.name, c) for s in scenarios for c in ctrls]
    assert all(r["error"].startswith("ValueError: ") for r in local)
    # a task whose worker dies (Ray retries it, then gives up) is an error row of the same form
    crashed = evaluate.run_suite(scenarios[:1], [_KillsItsWorker()], progress=False, labels=["dies"], backend="ray")
    assert set(crashed[0]) == {"scenario", "controller", "error"}
    assert crashed[0]["controller"] == "dies" and crashed[0]["error"].startswith("WorkerCrashedError: ")


@pytest.mark.parametrize("argv, needle", [
    (["--address", "auto"], "--address needs --backend ray"),
    (["--backend", "ray", "--address", "head-node"], "expected 'auto' or HOST:PORT"),
    (["--backend", "ray", "--address", "10.0.0.1:99999"], "port 1-65535"),
    (["--backend", "spark"], "invalid choice"),
])
def test_backend_usage_errors_exit_2_before_any_run(argv, needle, tmp_path, capsys):
    try:
        rc = evaluate.main(["--quick", "--out", str(tmp_path / "o"), *argv])
    except SystemExit as exc:  # argparse
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def test_address_nobody_listens_on_exits_2_quickly(ray_cluster, tmp_path, capsys):
    t0 = time.perf_counter()
    rc = evaluate.main(["--quick", "--backend", "ray", "--address", f"127.0.0.1:{_free_port()}",
                        "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "no Ray cluster answers there" in err and len(err.strip().splitlines()) == 1, err
    assert time.perf_counter() - t0 < 30.0
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("module, argv, what", [
    ("agents.evaluate", ["--quick", "--backend", "ray"], "irw-eval --backend ray"),
    ("agents.sweep", ["--sweep", "ppo_torque_seeds", "--out", "never"], "irw-sweep"),
])
def test_missing_ray_extra_is_one_line(module, argv, what, tmp_path):
    """Without Ray (hidden from the import system) the command says which extra to install."""
    code = (f"import sys; sys.modules['ray'] = None\nimport runpy; sys.argv = ['x', *{argv!r}]\n"
            f"runpy.run_module({module!r}, run_name='__main__')")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stderr.strip().endswith(f"{what} needs the 'ray' extra (ray is not installed): pip install \"irw_gym[ray]\"")
    assert len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()


def test_importing_the_package_needs_no_ray():
    code = ("import sys; sys.modules['ray'] = None\nimport irw_gym, agents\n"
            "from agents import evaluate, sweep, train, raycluster\n"
            "assert evaluate.main(['--version']) == 0\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip().startswith("irw-eval "), p.stdout + p.stderr


# ------------------------------------------------------------------------------ irw-sweep --
def _sweep_file(tmp_path: Path, name: str = "tiny", **over) -> Path:
    (tmp_path / "base.yaml").write_text(BASE_CONFIG)
    doc = {"name": name, "config": "base.yaml", "seeds": [1], "grid": {"hyperparams.learning_rate": ["3e-4", "1e-4"]},
           "total_timesteps": 256, "max_concurrent": 1, **over}
    text = yaml.safe_dump(doc, sort_keys=False).replace("'3e-4'", "3e-4").replace("'1e-4'", "1e-4")
    f = tmp_path / f"{name}.yaml"
    f.write_text(text)
    return f


def _monitor_mean(run_dir: Path, window: int = 10) -> float:
    """The mean reward of the last episodes, read from SB3's monitor files with the csv module."""
    eps = []
    for f in (run_dir / "monitor").glob("*.csv"):
        lines = f.read_text().splitlines()
        t0 = json.loads(lines[0][1:])["t_start"]
        eps += [(t0 + float(r["t"]), float(r["r"])) for r in csv.DictReader(lines[1:])]
    rewards = [r for _, r in sorted(eps)][-window:]
    return sum(rewards) / len(rewards)


def test_tiny_sweep_interrupted_and_resumed(ray_cluster, tmp_path):
    """Two trials, one at a time; Ctrl-C after the first has finished (exit 130, the second
    unfinished); --resume runs the second only; every trial has its run folder, config and summary row."""
    f = _sweep_file(tmp_path)
    out = tmp_path / "sweep"
    logfile = tmp_path / "sweep.log"
    with logfile.open("w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "agents.sweep", "--sweep", str(f), "--out", str(out),
                                 "--address", ray_cluster], cwd=tmp_path, env=_env(), stdout=fh,
                                stderr=subprocess.STDOUT)
        try:
            deadline = time.time() + 240
            while " finished: mean reward " not in logfile.read_text():
                assert proc.poll() is None and time.time() < deadline, logfile.read_text()
                time.sleep(0.2)
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
    log = logfile.read_text()
    assert proc.returncode == 130, log
    assert f"irw-sweep --resume {out}" in log
    first = json.loads((out / "summary.json").read_text())["trials"]
    # the second trial is unfinished, or not made yet when the Ctrl-C came between the two
    statuses = [r["status"] for r in first]
    assert statuses == ["finished", "unfinished"] or (statuses == ["finished"] and "1 not started" in log), log
    done_dir = out / first[0]["run_dir"]
    info_before = (done_dir / "train_info.json").read_text()
    mtime = (done_dir / "model.zip").stat().st_mtime_ns

    # irw-sweep refuses the folder without --force, and --force does not go with --resume
    assert sweep.main(["--sweep", str(f), "--out", str(out)]) == 2
    assert sweep.main(["--resume", str(out), "--force"]) == 2

    time.sleep(1.0)
    assert sweep.main(["--resume", str(out)]) == 0
    assert (done_dir / "train_info.json").read_text() == info_before  # not trained again
    assert (done_dir / "model.zip").stat().st_mtime_ns == mtime
    rows = json.loads((out / "summary.json").read_text())["trials"]
    assert [r["trial"] for r in rows][:len(first)] == [r["trial"] for r in first] and len(rows) == 2
    assert [r["params"]["hyperparams.learning_rate"] for r in rows] == [3e-4, 1e-4]
    for r in rows:
        assert r["status"] == "finished" and r["seed"] == 1 and r["timesteps"] == 256, r
        run = out / r["run_dir"]
        cfg = yaml.safe_load((run / "config.yaml").read_text())  # irw-train's resolved config
        assert cfg["hyperparams"]["learning_rate"] == r["params"]["hyperparams.learning_rate"]
        assert cfg["seed"] == 1 and cfg["total_timesteps"] == 256 and cfg["env_kwargs"]["control_frequency_hz"] == 10.0
        assert "irw-train" in (run / "command.txt").read_text() and (run / "model.zip").is_file()
        assert r["episodes"] >= 2 and r["mean_reward"] == pytest.approx(_monitor_mean(run), rel=1e-12)
        reported = [json.loads(ln) for ln in (out / "tune" / r["trial"] / "result.json").read_text().splitlines()]
        assert reported[-1]["final"] is True and reported[-1]["mean_reward"] == r["mean_reward"]
    md = (out / "summary.md").read_text()
    assert "hyperparams.learning_rate" in md and "final mean reward" in md and md.count("| finished") == 2
    with (out / "summary.csv").open() as fh:
        assert [row["status"] for row in csv.DictReader(fh)] == ["finished", "finished"]
    assert not (out / ".previous-sweep").exists()


def test_force_replaces_only_the_sweeps_own_files(ray_cluster, tmp_path, capsys):
    f = _sweep_file(tmp_path, "one", grid={}, seeds=[4], total_timesteps=64)
    out = tmp_path / "out"
    assert sweep.main(["--sweep", str(f), "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    (out / "trials" / "my_analysis.ipynb").write_text("{}")
    (out / "trials" / "my_empty_folder").mkdir()
    old = json.loads((out / "summary.json").read_text())["trials"][0]["trial"]
    capsys.readouterr()
    assert sweep.main(["--sweep", str(f), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert sweep.main(["--sweep", str(f), "--out", str(out), "--force"]) == 0
    new = json.loads((out / "summary.json").read_text())["trials"]
    assert len(new) == 1 and new[0]["trial"] != old and new[0]["status"] == "finished"
    assert not (out / "trials" / old).exists() and not (out / "tune" / old).exists()
    assert (out / "notes.txt").read_text() == "mine" and (out / "trials" / "my_analysis.ipynb").is_file()
    assert (out / "trials" / "my_empty_folder").is_dir()
    assert not (out / ".previous-sweep").exists()


def test_optuna_search_samples_within_its_space(ray_cluster, tmp_path):
    space = {"hyperparams.learning_rate": {"loguniform": ["1e-5", "1e-3"]}, "hyperparams.n_epochs": {"randint": [1, 3]},
             "policy_kwargs.net_arch": {"choice": [[8, 8], [16, 16]]}}
    f = _sweep_file(tmp_path, "opt", grid={}, search="optuna", num_samples=2, space=space, seeds=[2], total_timesteps=64,
                    max_concurrent=2)
    f.write_text(f.read_text().replace("'1e-5'", "1e-5").replace("'1e-3'", "1e-3"))
    out = tmp_path / "opt"
    assert sweep.main(["--sweep", str(f), "--out", str(out)]) == 0
    rows = json.loads((out / "summary.json").read_text())["trials"]
    assert len(rows) == 2
    for r in rows:
        p = r["params"]
        assert r["status"] == "finished" and r["seed"] == 2
        assert 1e-5 <= p["hyperparams.learning_rate"] <= 1e-3 and p["hyperparams.n_epochs"] in (1, 2)
        assert p["policy_kwargs.net_arch"] in ([8, 8], [16, 16])
        cfg = yaml.safe_load((out / r["run_dir"] / "config.yaml").read_text())
        assert cfg["hyperparams"]["learning_rate"] == p["hyperparams.learning_rate"]
        assert cfg["hyperparams"]["n_epochs"] == p["hyperparams.n_epochs"]
        assert cfg["policy_kwargs"]["net_arch"] == p["policy_kwargs.net_arch"]
    assert rows[0]["params"] != rows[1]["params"]


@pytest.mark.parametrize("over, needle", [
    ({"grid": {"hyperparams.learning_rate": ["fast"]}}, "hyperparams.learning_rate must be a number in (0, 1]"),
    ({"grid": {"hyperparams.n_stepz": [8]}}, "n_stepz"),
    ({"grid": {"learning_rate": [1]}}, "'learning_rate' is not a config key"),
    ({"grid": {"seed": [1, 2]}}, "give the seeds as 'seeds: [...]'"),
    ({"grid": {"env_kwargs.action_mode": ["force"]}}, "action_mode"),
    ({"grid": {"hyperparams.gamma": []}}, "grid.hyperparams.gamma must be a non-empty list"),
    ({"seeds": [1, 1]}, "seeds must differ"),
    ({"seeds": [-1]}, "seeds[] must be an integer in [0, 2147483647]"),
    ({"total_timesteps": 0}, "total_timesteps must be an integer in [1, 10000000000]"),
    ({"resources": {"gpus": 1}}, "resources must be a mapping {cpus: n}"),
    ({"search": "hyperband"}, "search must be 'optuna'"),
    ({"search": "optuna"}, "give no grid with it"),
    ({"search": "optuna", "grid": {}, "space": {"hyperparams.gamma": {"uniform": [0.9, 1.5]}}},
     "hyperparams.gamma must be a number in (0, 1]"),
    ({"search": "optuna", "grid": {}, "space": {"hyperparams.gamma": {"normal": [0.9, 0.1]}}}, "space.hyperparams.gamma"),
    ({"search": "optuna", "grid": {}, "seeds": [1, 2], "space": {"hyperparams.gamma": {"uniform": [0.9, 0.99]}}},
     "takes one seed"),
    ({"num_samples": 4}, "num_samples needs search: optuna"),
    ({"config": "no_such_config"}, "no_such_config"),
    ({"colour": "red"}, "unknown key(s) ['colour']"),
])
def test_bad_sweep_file_exits_2_before_anything(tmp_path, capsys, over, needle):
    f = _sweep_file(tmp_path, **over)
    rc = sweep.main(["--sweep", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, needle", [
    (["--sweep", "ppo_torque_seeds"], "--out is required"),
    (["--sweep", "no_such_sweep", "--out", "o"], "no_such_sweep"),
    (["--resume", "nowhere"], "not a sweep folder"),
    (["--sweep", "ppo_torque_seeds", "--out", "o", "--address", "x"], "expected 'auto' or HOST:PORT"),
    (["--sweep", "ppo_torque_seeds", "--out", "o", "--retry-errored"], "--retry-errored goes with --resume"),
])
def test_sweep_usage_errors_exit_2(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    rc = sweep.main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", sorted(p.stem for p in sweep.SWEEP_DIR.glob("*.yaml")))
def test_packaged_sweeps_resolve(name):
    s = sweep.load_sweep(name)
    assert s["base"]["algo"] in ("ppo", "sac") and sweep.n_trials(s) >= 2
    assert sweep.load_sweep(sweep.SWEEP_DIR / f"{name}.yaml") == s


def test_sweep_yaml_reads_exponents_as_numbers():
    assert yaml.load("[3e-4, 1.0e-4, 1e5, 10, '3e-4', fast]", Loader=sweep._Loader) == [3e-4, 1e-4, 1e5, 10, "3e-4", "fast"]


def test_ray_modules_import_one_way():
    """raycluster reads only sb3io; evaluate may use raycluster; sweep sits on train and raycluster
    (and nothing imports sweep), so the controllers, the registry and irw-eval know nothing of Tune."""
    import ast

    def agents_imports(mod: str) -> set[str]:
        tree = ast.parse((REPO / "agents" / f"{mod}.py").read_text())
        names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {f"agents.{a.name}" for n in ast.walk(tree)
                  if isinstance(n, ast.ImportFrom) and n.module == "agents" for a in n.names}
        return {m for m in names if m.startswith("agents.")}

    assert agents_imports("raycluster") == {"agents.sb3io"}
    assert agents_imports("sweep") <= {"agents.train", "agents.sb3io", "agents.raycluster"}
    for mod in ("sb3io", "controllers", "registry", "evaluate", "tuning", "train", "feedback"):
        if (REPO / "agents" / f"{mod}.py").is_file():
            assert "agents.sweep" not in agents_imports(mod), mod
    assert agents_imports("evaluate") & {"agents.raycluster"}
