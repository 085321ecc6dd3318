"""``irw-sweep``: ``irw-train`` over seeds and hyper-parameter grids (or an Optuna search) as Ray Tune trials.

Example::

    irw-sweep --sweep ppo_torque_seeds --out runs/sweep_lr       # a packaged sweep (irw_gym/configs/sweep/)
    irw-sweep --sweep my_sweep.yaml --out runs/mine --address auto
    irw-sweep --resume runs/sweep_lr                              # continue an interrupted sweep

A sweep file (YAML, ``configs/sweep/*.yaml``; ``3e-4`` is read as a number) has the keys

==================  ==========================================================================
config              the base training config: a packaged name (``ppo_torque``) or a YAML file
                    (relative to the sweep file's folder, else to the working directory), read
                    and checked like ``irw-train --config``
env                 the env id whose config section is used (default ``irw_gym/CoupledBogie-v0``)
seeds               list of seeds, each in [0, 2^31 - 1] (default ``[0]``)
grid                dotted config keys -> lists of values (``hyperparams.learning_rate: [3e-4, 1e-4]``,
                    ``env_kwargs.sensor_noise_std: [0.0, 0.01]``); every combination x every seed is a trial
set                 dotted config keys -> one value each, for every trial
search              ``optuna``: ``num_samples`` trials drawn from ``space`` by Ray Tune's OptunaSearch
                    (TPE, seeded by ``search_seed``, default 0), maximising the final mean reward;
                    one seed (``seeds: [s]``); excludes ``grid``
space               dotted config keys -> ``{uniform: [lo, hi]}``, ``{loguniform: [lo, hi]}``,
                    ``{randint: [lo, hi]}`` (integers lo .. hi - 1) or ``{choice: [a, b, ...]}``
num_samples         trials of the search (1-10000)
total_timesteps     environment steps of every trial (overrides the config's; also ``--total-timesteps``)
resources           per trial: ``{cpus: n}`` (default 1; Ray runs as many trials at once as the CPUs allow)
max_concurrent      at most this many trials at once (default: as the CPUs allow)
reward_window       the mean reward is over the last this many episodes (default 10)
name, description   labels
==================  ==========================================================================

Every trial is one ``irw-train`` run (``python -m agents.train``, the same code and the same
results as the command in its ``command.txt``) with its own run folder
``<out>/trials/<trial id>/``: ``trial.yaml`` (the config given to it), ``config.yaml`` (the
resolved config), ``args.yaml``, ``command.txt``, ``model.zip``, ``train_info.json``,
``monitor/``, ``tb/`` and ``train.log`` (its output). While it trains, the mean episode reward
of its last ``reward_window`` finished episodes (SB3 Monitor, the env's own reward) is reported
to Tune whenever an episode has finished (looked at every 2 s), and once more at the end with
the steps, the wall time and irw-train's status.

``--out DIR`` holds the sweep: ``sweep.yaml`` (the resolved sweep, read by ``--resume``),
``command.txt``, ``trials/``, ``tune/`` (Ray Tune's experiment folder) and the summary of the
trials (trial, seed, hyper-parameters, final mean reward, episodes, steps, wall time, status):
``summary.md`` (tabulate), ``summary.csv``, ``summary.json`` (strict JSON). Everything (the sweep
file, every trial's config as irw-train checks it, ``--out``, ``--address``, the extras) is
checked before anything runs or any folder is made; a bad value exits with code 2 and one line.
Without ``--force`` an ``--out`` that holds a sweep is refused; ``--force`` moves the earlier
sweep's files (:data:`OWNED`, nothing else in the folder) into ``<out>/.previous-sweep/`` and
deletes them once the new sweep has finished. Ctrl-C stops the sweep (Ray Tune saves its state;
exit 130); ``irw-sweep --resume DIR`` continues it: finished trials are not run again, an
unfinished trial starts again from its beginning (``--retry-errored`` also reruns failed ones).
Exit code 1 when a trial failed.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import itertools
import json
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Mapping

import yaml

from irw_gym.cli.common import CONFIG_DIR, ArgumentParser, packaged_file
from irw_gym.cli.outputs import OutputError

SWEEP_DIR = CONFIG_DIR / "sweep"
ALLOWED_KEYS = ("name", "description", "config", "env", "seeds", "grid", "set", "search", "space", "num_samples",
                "search_seed", "total_timesteps", "resources", "max_concurrent", "reward_window")
DISTRIBUTIONS = ("uniform", "loguniform", "randint", "choice")
METRIC = "mean_reward"
TUNE_DIR = "tune"
TRIALS_DIR = "trials"
POLL_S = 2.0


def _owned() -> tuple[str, ...]:
    from agents import train

    per_trial = ("trial.yaml", "train.log", ".trial.lock", *train.OWNED)
    return ("sweep.yaml", "command.txt", "summary.md", "summary.csv", "summary.json", f"{TUNE_DIR}/**/*",
            *(f"{TRIALS_DIR}/*/{p}" for p in per_trial))


#: The files irw-sweep writes in --out (glob patterns): what --force replaces (nothing else there).
OWNED = _owned()


class UsageError(ValueError):
    """A bad sweep file or command-line value (exit code 2)."""


# ------------------------------------------------------------------------------ sweep file -
class _Loader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads ``3e-4`` (no dot: a string in YAML 1.1) as a number."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?|[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+"
               r"|\.[0-9_]+(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def check_key(key: str, where: str) -> list[str]:
    """The parts of a dotted config key; UsageError for a top-level key irw-train does not know
    and for ``seed`` (the sweep's ``seeds``)."""
    from agents import train

    parts = key.split(".")
    if not all(parts) or parts[0] not in train.ALLOWED_KEYS:
        raise UsageError(f"{where}: {key!r} is not a config key; the first part must be one of {list(train.ALLOWED_KEYS)}")
    if parts[0] == "seed":
        raise UsageError(f"{where}: {key!r}: give the seeds as 'seeds: [...]'")
    return parts


def set_dotted(cfg: dict, key: str, value: Any, where: str) -> None:
    """``cfg[a][b] = value`` for ``key`` ``a.b`` (mappings made on the way); UsageError (see
    :func:`check_key`) or for a path through a value that is not a mapping."""
    parts = check_key(key, where)
    node = cfg
    for p in parts[:-1]:
        if node.get(p) is None:
            node[p] = {}
        if not isinstance(node[p], dict):
            raise UsageError(f"{where}: {key!r}: {p!r} is not a mapping in the config")
        node = node[p]
    node[parts[-1]] = copy.deepcopy(value)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_distribution(key: str, spec: Any, where: str) -> list:
    """The values a distribution can take at its ends (to check against irw-train's ranges)."""
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise UsageError(f"{where}: space.{key} must be one of {{uniform: [lo, hi]}}, {{loguniform: [lo, hi]}}, "
                         f"{{randint: [lo, hi]}}, {{choice: [a, b, ...]}}, got {spec!r}")
    kind, arg = next(iter(spec.items()))
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise UsageError(f"{where}: space.{key}.choice must be a non-empty list, got {arg!r}")
        return list(arg)
    if not (isinstance(arg, list) and len(arg) == 2 and all(_number(a) for a in arg) and arg[0] < arg[1]):
        raise UsageError(f"{where}: space.{key}.{kind} must be [lo, hi] with numbers lo < hi, got {arg!r}")
    if kind == "loguniform" and arg[0] <= 0:
        raise UsageError(f"{where}: space.{key}.loguniform needs lo > 0, got {arg!r}")
    if kind == "randint":
        if not all(isinstance(a, int) for a in arg):
            raise UsageError(f"{where}: space.{key}.randint must be [lo, hi] with integers (hi excluded), got {arg!r}")
        return [arg[0], arg[1] - 1]
    return [float(arg[0]), float(arg[1])]


def _int(where: str, key: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise UsageError(f"{where}: {key} must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def _resolve_base(spec: Any, sweep_file: Path | None, where: str) -> str:
    if not isinstance(spec, str) or not spec:
        raise UsageError(f"{where}: config must be a packaged config name or a YAML file, got {spec!r}")
    if sweep_file is not None and not Path(spec).is_absolute():
        near = sweep_file.parent / spec
        if near.is_file():
            return str(near.absolute())
    return str(Path(spec).absolute()) if Path(spec).is_file() else spec


def load_sweep(spec: str | Path, total_timesteps: int | None = None) -> dict:
    """The resolved sweep of a sweep file or packaged sweep name (module docstring), checked:
    ``{"name", "description", "base", "config", "env", "seeds", "grid", "set", "search", "space",
    "num_samples", "search_seed", "total_timesteps", "resources", "max_concurrent", "reward_window"}``
    with ``base`` the resolved training config. UsageError (one line) for the first bad value."""
    p, known = packaged_file(spec, SWEEP_DIR)
    if p is None:
        raise UsageError(f"--sweep {spec!r}: no such file and no packaged sweep of that name (known: {known})")
    try:
        data = yaml.load(p.read_text(), Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise UsageError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, Mapping):
        raise UsageError(f"{p}: a sweep file is a mapping (keys: {list(ALLOWED_KEYS)})")
    return resolve_sweep(dict(data), str(p), p, total_timesteps)


def resolve_sweep(data: dict, where: str, sweep_file: Path | None = None, total_timesteps: int | None = None) -> dict:
    """:func:`load_sweep` on the mapping of a sweep file."""
    from agents import train

    bad = sorted(set(data) - set(ALLOWED_KEYS))
    if bad:
        raise UsageError(f"{where}: unknown key(s) {bad}; allowed: {list(ALLOWED_KEYS)}")
    if "config" not in data:
        raise UsageError(f"{where}: config (the base training config) is missing")
    env = data.get("env", train.DEFAULT_ENV_ID)
    if not isinstance(env, str):
        raise UsageError(f"{where}: env must be an env id, got {env!r}")
    config = _resolve_base(data["config"], sweep_file, where)
    try:
        base = train.load_config(config, env)
    except train.ConfigError as exc:
        raise UsageError(f"{where}: config: {exc}") from None
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise UsageError(f"{where}: seeds must be a non-empty list of integers, got {seeds!r}")
    seeds = [_int(where, "seeds[]", s, 0, 2**31 - 1) for s in seeds]
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"{where}: seeds must differ, got {seeds}")
    out = {"name": str(data.get("name", Path(where).stem)), "description": str(data.get("description", "")),
           "config": config, "env": env, "base": base, "seeds": seeds, "grid": {}, "set": {}, "search": None,
           "space": {}, "num_samples": 1, "search_seed": 0, "total_timesteps": None, "resources": {"cpus": 1},
           "max_concurrent": None, "reward_window": 10}
    for key in ("grid", "set", "space"):
        val = data.get(key) or {}
        if not isinstance(val, Mapping) or not all(isinstance(k, str) for k in val):
            raise UsageError(f"{where}: {key} must be a mapping of dotted config keys, got {val!r}")
        for k in val:
            check_key(k, f"{where}: {key}")
        out[key] = dict(val)
    for key, values in out["grid"].items():
        if not isinstance(values, list) or not values:
            raise UsageError(f"{where}: grid.{key} must be a non-empty list of values, got {values!r}")
    search = data.get("search")
    if search not in (None, "optuna"):
        raise UsageError(f"{where}: search must be 'optuna' or absent (a grid), got {search!r}")
    out["search"] = search
    if search:
        if out["grid"]:
            raise UsageError(f"{where}: search: optuna draws from space; give no grid with it")
        if not out["space"]:
            raise UsageError(f"{where}: search: optuna needs a space of distributions")
        if len(seeds) != 1:
            raise UsageError(f"{where}: search: optuna takes one seed (seeds: [s]), got {seeds}; "
                             "repeat the best point over seeds with a grid sweep")
        out["num_samples"] = _int(where, "num_samples", data.get("num_samples", 8), 1, 10000)
        out["search_seed"] = _int(where, "search_seed", data.get("search_seed", 0), 0, 2**31 - 1)
    else:
        for key in ("space", "num_samples", "search_seed"):
            if data.get(key) is not None and data.get(key) != {}:
                raise UsageError(f"{where}: {key} needs search: optuna")
    tt = total_timesteps if total_timesteps is not None else data.get("total_timesteps")
    if tt is not None:
        out["total_timesteps"] = _int("--total-timesteps" if total_timesteps is not None else where,
                                      "total_timesteps", tt, 1, 10**10)
    res = data.get("resources") or {}
    if not isinstance(res, Mapping) or set(res) - {"cpus"}:
        raise UsageError(f"{where}: resources must be a mapping {{cpus: n}}, got {res!r}")
    out["resources"] = {"cpus": _int(where, "resources.cpus", res.get("cpus", 1), 1, 1024)}
    if data.get("max_concurrent") is not None:
        out["max_concurrent"] = _int(where, "max_concurrent", data["max_concurrent"], 1, 10000)
    out["reward_window"] = _int(where, "reward_window", data.get("reward_window", 10), 1, 100000)
    check_trial_configs(out, where)
    return out


def _encoded(sweep: Mapping, key: str) -> bool:
    """Whether a search's ``choice`` of ``key`` goes to Optuna as JSON text (Optuna's categorical
    values are scalars; a list such as ``net_arch: [64, 64]`` is not)."""
    spec = sweep["space"].get(key) if sweep["search"] else None
    return bool(spec) and "choice" in spec and any(isinstance(v, (list, dict)) for v in spec["choice"])


def trial_params(sweep: Mapping, params: Mapping[str, Any]) -> dict:
    """A trial's parameters as Tune gave them, with choices sent as JSON text read back."""
    return {k: json.loads(v) if _encoded(sweep, k) and isinstance(v, str) else v for k, v in params.items()}


def trial_config(sweep: Mapping, params: Mapping[str, Any], where: str = "trial") -> dict:
    """The irw-train config of one trial: the base config, ``set``, the trial's ``params``
    (dotted keys; ``seed``; as Tune gives them) and ``total_timesteps``."""
    cfg = copy.deepcopy(dict(sweep["base"]))
    for key, value in sweep["set"].items():
        set_dotted(cfg, key, value, f"{where}: set")
    for key, value in trial_params(sweep, params).items():
        if key != "seed":
            set_dotted(cfg, key, value, where)
    if "seed" in params:
        cfg["seed"] = int(params["seed"])
    if sweep["total_timesteps"] is not None:
        cfg["total_timesteps"] = int(sweep["total_timesteps"])
    return cfg


def check_trial_configs(sweep: Mapping, where: str) -> None:
    """Every grid point (or every end of every search distribution) as irw-train checks its config:
    keys, value ranges, env kwargs (the env is built once per distinct kwargs) and a trial
    construction of the model; UsageError naming the sweep file and the trial's values."""
    from agents import train

    points: list[dict] = []
    if sweep["search"]:
        ends = {k: _check_distribution(k, s, where) for k, s in sweep["space"].items()}
        low = {k: v[0] for k, v in ends.items()}
        points = [low] + [{**low, k: v} for k, vs in ends.items() for v in vs[1:]]
    else:
        keys = list(sweep["grid"])
        points = [dict(zip(keys, combo)) for combo in itertools.product(*(sweep["grid"][k] for k in keys))]
    seen_env, seen = [], []
    for point in points:
        label = ", ".join(f"{k}={v!r}" for k, v in point.items()) or "the base config"
        cfg = trial_config(sweep, {**point, "seed": sweep["seeds"][0]}, where)
        try:
            train.validate_config(cfg, where=f"{where} ({label})")
            cfg["env_id"] = sweep["env"]
            ek = cfg.get("env_kwargs") or {}
            if ek not in seen_env:
                train.check_env_kwargs(sweep["env"], ek)
                seen_env.append(ek)
            if cfg not in seen:
                train.trial_construction(cfg)
                seen.append(cfg)
        except train.ConfigError as exc:
            msg = str(exc)
            raise UsageError(msg if msg.startswith(where) else f"{where} ({label}): {msg}") from None


def param_space(sweep: Mapping) -> dict:
    """Ray Tune's param space: ``seed`` and every swept key (grid_search, or the distributions)."""
    from ray import tune

    if sweep["search"]:
        space = {"seed": sweep["seeds"][0]}
        for key, spec in sweep["space"].items():
            kind, arg = next(iter(spec.items()))
            if kind == "choice":
                space[key] = tune.choice([json.dumps(v) for v in arg] if _encoded(sweep, key) else arg)
            else:
                space[key] = getattr(tune, kind)(*arg)
        return space
    return {"seed": tune.grid_search(list(sweep["seeds"])),
            **{k: tune.grid_search(list(v)) for k, v in sweep["grid"].items()}}


def swept_keys(sweep: Mapping) -> list[str]:
    return list(sweep["space"] if sweep["search"] else sweep["grid"])


# ------------------------------------------------------------------------------ one trial -
def read_episodes(run_dir: Path, since: float = 0.0) -> list[tuple[float, float, int]]:
    """(end time [s since the epoch], reward, length) of every finished episode in the SB3 Monitor
    files of ``run_dir`` written by a run that started at or after ``since``, in the order they ended."""
    eps = []
    for f in sorted(Path(run_dir).glob("monitor/**/*monitor.csv")):
        try:
            lines = f.read_text().splitlines()
        except OSError:
            continue
        if not lines or not lines[0].startswith("#"):
            continue
        try:
            t_start = float(json.loads(lines[0][1:])["t_start"])
        except (ValueError, KeyError, TypeError):
            continue
        if t_start < since:
            continue  # an earlier attempt's file, about to be moved aside by irw-train --force
        for row in lines[2:]:
            cells = row.split(",")
            if len(cells) < 3:
                continue  # a line being written
            try:
                eps.append((t_start + float(cells[2]), float(cells[0]), int(cells[1])))
            except ValueError:
                continue
    return sorted(eps)


def episode_metrics(eps, window: int) -> dict:
    rewards = [r for _, r, _ in eps[-window:]]
    return {METRIC: float(sum(rewards) / len(rewards)) if rewards else float("nan"), "episodes": len(eps),
            "episode_steps": int(sum(n for _, _, n in eps))}


def _die_with_parent_fn():
    """A preexec function: the child gets SIGTERM when the thread that started it dies (Linux
    prctl PR_SET_PDEATHSIG), so that a trial stopped by Tune stops its irw-train run, which then
    saves its model (status interrupted) like on Ctrl-C; a no-op elsewhere."""
    try:
        import ctypes

        prctl = ctypes.CDLL("libc.so.6", use_errno=True).prctl  # looked up before the fork
    except (OSError, AttributeError):
        return None

    def preexec():
        prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG

    return preexec


@contextlib.contextmanager
def _trial_lock(run_dir: Path, timeout_s: float = 300.0):
    """An exclusive lock on the trial's folder, held by the trial and its irw-train process (the
    file descriptor is inherited): a restarted trial waits until an earlier attempt's irw-train has
    saved and ended. Yields the descriptor to pass on."""
    import fcntl

    fd = os.open(run_dir / ".trial.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        t0 = time.time()
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.time() - t0 > timeout_s:
                    raise RuntimeError(f"{run_dir}: an earlier irw-train run still holds the trial folder") from None
                time.sleep(0.5)
        yield fd
    finally:
        os.close(fd)


def _trial(params: dict, spec: dict) -> None:
    """One Ray Tune trial: ``irw-train`` in a child process on the trial's config, reporting the
    mean episode reward to Tune while it trains and the final numbers when it has finished."""
    from ray import tune

    from irw_gym.cli.outputs import atomic_write

    trial_id = tune.get_context().get_trial_id()
    sweep = spec["sweep"]
    run_dir = Path(spec["out"]) / TRIALS_DIR / trial_id
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = trial_config(sweep, params)
    cfg_file = run_dir / "trial.yaml"
    argv = ["--config", str(cfg_file), "--env", sweep["env"], "--log-folder", str(run_dir.parent),
            "--run-name", trial_id, "--seed", str(cfg["seed"]), "--force", "--no-progress-bar"]
    cwd = spec["cwd"] if os.path.isdir(spec["cwd"]) else str(run_dir)
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    window = int(sweep["reward_window"])
    with _trial_lock(run_dir) as lock_fd:
        atomic_write(cfg_file, f"# irw-sweep trial {trial_id} of {sweep['name']}\n"
                     + yaml.safe_dump({"default": cfg}, sort_keys=False))
        t0 = time.time()
        with open(run_dir / "train.log", "w") as log:
            log.write(f"$ irw-train {shlex.join(argv)}\n")
            log.flush()
            proc = subprocess.Popen([sys.executable, "-m", "agents.train", *argv], cwd=cwd, env=env, stdout=log,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
                                    pass_fds=(lock_fd,), preexec_fn=_die_with_parent_fn())
            seen = 0
            try:
                while True:
                    try:
                        rc = proc.wait(timeout=POLL_S)
                        break
                    except subprocess.TimeoutExpired:
                        pass
                    eps = read_episodes(run_dir, since=t0 - 1.0)
                    if len(eps) > seen:
                        seen = len(eps)
                        tune.report({**episode_metrics(eps, window), "final": False,
                                     "wall_time_s": round(time.time() - t0, 1)})
            finally:
                if proc.poll() is None:
                    proc.terminate()
                    proc.wait(timeout=60)
    wall = time.time() - t0
    if rc != 0:
        tail = [ln for ln in (run_dir / "train.log").read_text(errors="replace").splitlines() if ln.strip()]
        raise RuntimeError(f"irw-train exited with code {rc}: {tail[-1] if tail else ''} "
                           f"(see {TRIALS_DIR}/{trial_id}/train.log)")
    info = json.loads((run_dir / "train_info.json").read_text())
    eps = read_episodes(run_dir, since=t0 - 1.0)
    tune.report({**episode_metrics(eps, window), "final": True, "wall_time_s": round(wall, 1),
                 "timesteps": int(info["num_timesteps"]), "status": info["status"]})


def _trial_dirname(trial) -> str:
    return trial.trial_id


def make_trainable(sweep: Mapping, out: Path):
    """The Tune trainable of a sweep: :func:`_trial` with its parameters and resources."""
    from ray import tune

    spec = {"sweep": dict(sweep), "out": str(Path(out).absolute()), "cwd": os.getcwd()}
    return tune.with_resources(tune.with_parameters(_trial, spec=spec), {"cpu": int(sweep["resources"]["cpus"])})


# ------------------------------------------------------------------------------ progress --
def _progress_callback(sweep: Mapping):
    """A Tune callback printing one line when a trial starts, reports (at most every 30 s per
    trial) and ends, with the count of ended trials out of the planned ones."""
    from ray import tune

    keys, total = swept_keys(sweep), n_trials(sweep)

    def label(trial) -> str:
        cfg = trial_params(sweep, trial.config or {})
        vals = ", ".join(f"{k}={_value(cfg.get(k))}" for k in keys)
        return f"trial {trial.trial_id} (seed {cfg.get('seed')}{', ' + vals if vals else ''})"

    class Progress(tune.Callback):
        def __init__(self):
            self.last: dict[str, float] = {}
            self.ended: set[str] = set()

        def count(self, trials) -> str:
            self.ended |= {t.trial_id for t in trials if t.status in ("TERMINATED", "ERROR")}
            return f"[{len(self.ended)}/{total} trials ended]"

        def on_trial_start(self, iteration, trials, trial, **info):
            print(f"irw-sweep: {label(trial)} started {self.count(trials)}", flush=True)

        def on_trial_result(self, iteration, trials, trial, result, **info):
            now = time.time()
            if result.get("final") or now - self.last.get(trial.trial_id, 0.0) < 30.0:
                return
            self.last[trial.trial_id] = now
            print(f"irw-sweep: {label(trial)}: {result.get('episodes')} episodes, mean reward "
                  f"{_fmt(result.get(METRIC))}, {result.get('wall_time_s')} s", flush=True)

        def on_trial_complete(self, iteration, trials, trial, **info):
            self.ended.add(trial.trial_id)
            r = trial.last_result or {}
            print(f"irw-sweep: {label(trial)} {r.get('status', 'finished')}: mean reward {_fmt(r.get(METRIC))}, "
                  f"{r.get('timesteps')} steps in {r.get('wall_time_s')} s {self.count(trials)}", flush=True)

        def on_trial_error(self, iteration, trials, trial, **info):
            self.ended.add(trial.trial_id)
            print(f"irw-sweep: {label(trial)} failed (see {TRIALS_DIR}/{trial.trial_id}/train.log) "
                  f"{self.count(trials)}", flush=True)

    return Progress()


def _value(v) -> str:
    """A hyper-parameter value as shown in the tables (floats to 4 significant digits; exact in CSV and JSON)."""
    return f"{v:.4g}" if isinstance(v, float) else json.dumps(v)


def _fmt(x, spec: str = "{:.2f}") -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else spec.format(x)


# ------------------------------------------------------------------------------ summary ---
def summary_rows(trials, sweep: Mapping) -> list[dict]:
    """One row per trial (Ray Tune's ``Trial`` objects of the experiment), in the order Tune made
    them (the number that starts the trial's experiment tag; a restored experiment lists them in
    another order)."""
    keys = swept_keys(sweep)
    rows = []
    for t in sorted(trials, key=_creation_index):
        m = dict(t.last_result or {})
        cfg = trial_params(sweep, t.config or {})
        error = None
        if t.status == "ERROR":
            status = "error"
            text = Path(t.error_file).read_text(errors="replace") if t.error_file and Path(t.error_file).is_file() else ""
            lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
            error = lines[-1] if lines else "failed"
        elif t.status == "TERMINATED" and m.get("final"):
            status = m.get("status", "finished")
        else:
            status = "unfinished"
        reward = m.get(METRIC)
        rows.append({"trial": t.trial_id, "seed": cfg.get("seed"), "params": {k: cfg.get(k) for k in keys},
                     "mean_reward": reward if isinstance(reward, (int, float)) and math.isfinite(reward) else None,
                     "episodes": m.get("episodes"), "timesteps": m.get("timesteps"),
                     "wall_time_s": m.get("wall_time_s"), "status": status, "run_dir": f"{TRIALS_DIR}/{t.trial_id}",
                     "error": error})
    return rows


def _creation_index(trial) -> tuple[int, str]:
    head = str(getattr(trial, "experiment_tag", "") or "").split("_", 1)[0]
    return (int(head) if head.isdigit() else 1 << 62, trial.trial_id)


def summary_markdown(rows: list[dict], keys: list[str], window: int) -> str:
    from tabulate import tabulate

    table = [[r["trial"], r["seed"], *(_value(r["params"][k]) for k in keys), _fmt(r["mean_reward"]),
              "" if r["episodes"] is None else r["episodes"], "" if r["timesteps"] is None else r["timesteps"],
              _fmt(r["wall_time_s"], "{:.0f}"), r["status"]] for r in rows]
    headers = ["trial", "seed", *keys, f"final mean reward (last {window} episodes)", "episodes", "steps",
               "wall time [s]", "status"]
    return tabulate(table, headers=headers, tablefmt="github", disable_numparse=True)


def write_summary(out: Path, rows: list[dict], keys: list[str], sweep: Mapping) -> str:
    from irw_gym.cli.outputs import atomic_path, atomic_write, write_json

    md = summary_markdown(rows, keys, int(sweep["reward_window"]))
    atomic_write(out / "summary.md", f"# irw-sweep {sweep['name']}\n\n{md}\n")
    write_json(out / "summary.json", {"sweep": sweep["name"], "metric": METRIC, "reward_window": sweep["reward_window"],
                                      "trials": rows})
    with atomic_path(out / "summary.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", "seed", *keys, "mean_reward", "episodes", "timesteps", "wall_time_s", "status", "run_dir"])
        for r in rows:
            w.writerow([r["trial"], r["seed"], *(json.dumps(r["params"][k]) for k in keys), r["mean_reward"],
                        r["episodes"], r["timesteps"], r["wall_time_s"], r["status"], r["run_dir"]])
    return md


# ------------------------------------------------------------------------------ CLI -------
def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="irw-sweep", description=__doc__.split("\n\n")[0],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--sweep", default=None, metavar="FILE|NAME",
                   help="sweep YAML file, or the name of a packaged one (irw_gym/configs/sweep/)")
    g.add_argument("--resume", type=Path, default=None, metavar="DIR",
                   help="continue the interrupted sweep in DIR (its --out): finished trials are not run again")
    p.add_argument("--out", type=Path, default=None, help="output folder of the sweep (with --sweep)")
    p.add_argument("--force", action="store_true",
                   help="replace irw-sweep's own files of an earlier sweep in --out (nothing else there)")
    p.add_argument("--total-timesteps", type=int, default=None, help="environment steps of every trial")
    p.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                   help="a running Ray cluster (auto: the one started on this machine with 'ray start --head'; "
                        "default: a new local Ray on this machine's cores)")
    p.add_argument("--retry-errored", action="store_true", help="with --resume: run failed trials again too")
    return p


def _fail(msg: str) -> int:
    print(f"irw-sweep: error: {msg}", file=sys.stderr)
    return 2


def prepare(args) -> tuple[dict, Path]:
    """Everything checked without writing (UsageError, OutputError, MissingExtraError)."""
    from agents import sb3io
    from agents.raycluster import check_address, require_ray
    from irw_gym.cli.outputs import check_output_dir

    sb3io.require_train_extra("irw-sweep")
    require_ray("irw-sweep", tune=True)
    try:
        check_address(args.address)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.resume is not None:
        out = args.resume
        for flag, bad in (("--out", args.out is not None), ("--force", args.force),
                          ("--total-timesteps", args.total_timesteps is not None)):
            if bad:
                raise UsageError(f"{flag} does not go with --resume (the sweep continues as it was started)")
        if not (out / "sweep.yaml").is_file() or not (out / TUNE_DIR).is_dir():
            raise UsageError(f"--resume {out}: not a sweep folder of irw-sweep (no sweep.yaml and {TUNE_DIR}/)")
        from ray import tune

        if not tune.Tuner.can_restore(str((out / TUNE_DIR).absolute())):
            raise UsageError(f"--resume {out}: Ray Tune finds no experiment state in {out / TUNE_DIR}")
        sweep = yaml.safe_load((out / "sweep.yaml").read_text())
        check_output_dir(out, (), False, "--resume")  # writable
        return sweep, out
    if args.retry_errored:
        raise UsageError("--retry-errored goes with --resume")
    if args.out is None:
        raise UsageError("--out is required with --sweep")
    sweep = load_sweep(args.sweep, args.total_timesteps)
    if sweep["search"] == "optuna":
        require_ray("irw-sweep's search: optuna", tune=True, optuna=True)
    check_output_dir(args.out, OWNED, args.force, "--out")
    return sweep, args.out


def main(argv: list[str] | None = None) -> int:
    from agents.raycluster import RayConnectError
    from agents.sb3io import MissingExtraError

    argv_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv_list)
    try:
        sweep, out = prepare(args)
    except (UsageError, OutputError, MissingExtraError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail("interrupted before the sweep started; nothing was written")
    try:
        return _run(args, argv_list, sweep, out)
    except RayConnectError as exc:  # raised while connecting, before any trial
        return _fail(str(exc))
    except KeyboardInterrupt:
        print(f"irw-sweep: interrupted; continue with: irw-sweep --resume {out}", file=sys.stderr)
        return 130


def _run(args, argv_list, sweep: dict, out: Path) -> int:
    from agents.raycluster import session
    from irw_gym.cli.outputs import atomic_write, restore, set_aside

    keys = swept_keys(sweep)
    backup = None
    # Tune's own console output off (verbose=0 still prints a banner with the new output engine);
    # irw-sweep prints its progress lines and the summary
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    import logging

    logging.getLogger("ray.tune.analysis.experiment_analysis").setLevel(logging.ERROR)  # "no metrics yet" of pending trials
    if sweep["search"]:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
    with session(args.address) as ray:
        from ray import tune

        if args.resume is None:
            backup = set_aside(out, OWNED, ".previous-sweep") if args.force else None
            try:
                out.mkdir(parents=True, exist_ok=True)
                atomic_write(out / "sweep.yaml", f"# irw-sweep: the resolved sweep {sweep['name']} (read by --resume)\n"
                             + yaml.safe_dump(sweep, sort_keys=False))
                atomic_write(out / "command.txt", f"{shlex.join(['irw-sweep', *argv_list])}\n# cwd: {os.getcwd()}\n")
                tuner = tune.Tuner(
                    make_trainable(sweep, out), param_space=param_space(sweep),
                    tune_config=_tune_config(sweep),
                    run_config=tune.RunConfig(name=TUNE_DIR, storage_path=str(out.absolute()), verbose=0,
                                              callbacks=[_progress_callback(sweep)]))
            except BaseException:
                restore(backup, out, OWNED)
                raise
            print(f"irw-sweep: {sweep['name']}: {_count(sweep)} on Ray ({int(ray.cluster_resources().get('CPU', 0))} "
                  f"CPUs, {sweep['resources']['cpus']} per trial); trial folders in {out / TRIALS_DIR}", flush=True)
        else:
            tuner = tune.Tuner.restore(str((out / TUNE_DIR).absolute()), trainable=make_trainable(sweep, out),
                                       resume_unfinished=True, restart_errored=args.retry_errored)
            print(f"irw-sweep: resuming {sweep['name']} in {out}", flush=True)
        t0 = time.time()
        try:
            tuner.fit()
        except Exception:  # Tune failed (not an interrupt): the earlier sweep's files come back
            if backup is not None:
                restore(backup, out, OWNED)
            raise
        wall = time.time() - t0
        rows = summary_rows(tune.ExperimentAnalysis(str((out / TUNE_DIR).absolute())).trials, sweep)
    md = write_summary(out, rows, keys, sweep)
    print(md)
    unfinished = sum(r["status"] == "unfinished" for r in rows)
    errored = sum(r["status"] == "error" for r in rows)
    # a Ctrl-C between two trials ends Tune before it has made the next ones: not started, not done
    not_started = max(n_trials(sweep) - len(rows), 0)
    print(f"irw-sweep: {len(rows)} trials in {wall:.0f} s: {len(rows) - unfinished - errored} ended, {errored} failed, "
          f"{unfinished} unfinished" + (f", {not_started} not started" if not_started else "")
          + f"; summary in {out}/summary.md, summary.csv, summary.json")
    if unfinished or not_started:
        print(f"irw-sweep: interrupted; continue with: irw-sweep --resume {out}", file=sys.stderr)
        return 130
    _discard_previous(out)
    return 1 if errored else 0


def _discard_previous(out: Path) -> None:
    """Delete the earlier sweep's files that --force set aside in ``<out>/.previous-sweep/`` (the
    new sweep has finished) and the folders of ``out`` they leave empty (a trial's, Tune's)."""
    from irw_gym.cli.outputs import discard

    backup = out / ".previous-sweep"
    if not backup.is_dir():
        return
    folders = {out / f.parent.relative_to(backup) for f in backup.rglob("*") if f.is_file()}
    discard(backup)
    for d in sorted(folders, key=lambda p: -len(p.parts)):
        while d != out and d.is_relative_to(out):
            with contextlib.suppress(OSError):
                d.rmdir()  # only an empty folder goes
            d = d.parent


def n_trials(sweep: Mapping) -> int:
    """The number of trials of a sweep (every grid point x every seed, or the search's samples)."""
    if sweep["search"]:
        return int(sweep["num_samples"])
    return len(sweep["seeds"]) * math.prod(len(v) for v in sweep["grid"].values())


def _count(sweep: Mapping) -> str:
    if sweep["search"]:
        return f"{sweep['num_samples']} trials of an Optuna search over {', '.join(sweep['space'])}"
    return f"{n_trials(sweep)} trials ({len(sweep['seeds'])} seeds" + "".join(f" x {len(v)} {k}" for k, v in sweep["grid"].items()) + ")"


def _tune_config(sweep: Mapping):
    from ray import tune

    kw = {"trial_dirname_creator": _trial_dirname, "max_concurrent_trials": sweep["max_concurrent"]}
    if sweep["search"]:
        from ray.tune.search.optuna import OptunaSearch

        kw.update(search_alg=OptunaSearch(seed=int(sweep["search_seed"])), metric=METRIC, mode="max",
                  num_samples=int(sweep["num_samples"]))
    return tune.TuneConfig(**kw)


if __name__ == "__main__":
    sys.exit(main())
