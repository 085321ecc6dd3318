"""``irw-train``: train an SB3 agent on ``irw_gym/CoupledBogie-v0`` from a YAML config.

Example::

    irw-train --config configs/train/ppo_torque.yaml --total-timesteps 300000 --seed 1 \\
              --log-folder logs/train --run-name ppo_torque_s1

Config files (``configs/train/*.yaml``, read with ``yaml.safe_load``, nothing is evaluated)
follow the RL Zoo layout: a ``default:`` section and one section per env id; the section
of the env id (``--env``, default ``irw_gym/CoupledBogie-v0``) is merged over ``default``
(nested mappings merged key by key). Allowed keys of a section:

==================  ==========================================================================
algo                ``ppo``, ``sac``, ``td3`` or ``a2c``
policy              SB3 policy name (``MlpPolicy``)
policy_kwargs       passed to the policy; ``activation_fn`` as a name (``tanh``, ``relu``, ``elu``)
hyperparams         keyword arguments of the algorithm's constructor (checked against it)
env_kwargs          keyword arguments of ``gymnasium.make(env_id, ...)`` (checked against the env)
normalize           ``false`` or a mapping of VecNormalize options (``norm_obs``, ``norm_reward``,
                    ``clip_obs``, ``clip_reward``); gamma is taken from the algorithm
n_envs              number of environments (overridden by ``--n-envs``)
vec_env             ``vector`` (default: the env's own vector env, all envs in this process with
                    their physics on a thread pool, :class:`irw_gym.envs.sb3.SB3VecEnv`),
                    ``subproc`` (one process per env, SubprocVecEnv) or ``dummy`` (all in this
                    process, one after the other, DummyVecEnv); the three give the same
                    transitions for the same seed
num_threads         threads of the ``vector`` env (default: the cores this process may use; 1: all
                    envs in the training thread)
total_timesteps     overridden by ``--total-timesteps``
seed                overridden by ``--seed``
checkpoint_freq     save a checkpoint every this many environment steps (0: none)
torch_threads       torch intra-op threads (default 1: one core per training process)
action_offset       added to the policy's action before the env (clipped to [-1, 1]), so that the
                    policy's zero action is a chosen operating point (stiffness mode:
                    ``coupling: single_axle`` with -1/3 makes action 0 exactly eq. 7); applied
                    by :class:`agents.controllers.ActionOffsetWrapper`, stored in config.yaml so
                    that :func:`agents.registry.load_policy` applies it too
action_scale        multiplies the policy's action first (env action = clip(offset + scale x a)):
                    the authority of a residual policy (0.2: +-3 kN m in torque mode)
residual_base       a non-learned controller of the registry (``classical``, ``classical_stiffness``:
                    :func:`agents.registry.residual_base_names`) whose action the policy's (scaled)
                    action is added to: residual RL (:class:`agents.controllers.ResidualWrapper`)
residual_curves_only  true: the residual acts only where a coupling is on a curve (track-database
                    curvature >= 1e-4 1/m); on tangent track the base acts alone (default false)
residual_flange_fade_m  ``[y0, y1]`` [m]: the residual fades out linearly as the larger |lateral
                    displacement sensor| of a coupling's two wheelsets goes from y0 to y1
                    (0 < y0 < y1 <= 0.02); from y1 on (toward the flange) the base acts alone
                    (default null: no fade). Both gates: :class:`agents.controllers.ResidualGate`
residual_flange_ramp_m  ``[y0, y1]`` [m]: the other way round, the residual ramps in from 0 at y0 to 1
                    at y1 (the base alone while both wheelsets of the pair run on the tread);
                    excludes residual_flange_fade_m (default null)
residual_flange_lock  true: the residual acts on a pair only from the moment both of its wheelsets
                    have run at the same flange for 1 s, latched until both are back within 3 mm
                    for 1 s (agents.feedback.GATE_LOCK); the policy's own action, which takes one
                    wheelset off the flange, does not shut it. Excludes the fade and the ramp
                    (default false)
residual_flange_lock_alpha_mrad  a number in (0, 50] [mrad] (with residual_flange_lock): the lock
                    also needs the pair's attack angles, estimated by the base from the frames' yaw
                    sensors, at least this large on average over its second: a pair at its flange
                    with the attack angle that wears it, not one on its tread next to the flange
                    (default null: no attack-angle test)
residual_flange_lock_alpha_max_mrad  a number in (0, 50] [mrad] above residual_flange_lock_alpha_mrad:
                    that mean must also be at most this large at the lock, and a locked pair whose
                    mean grows beyond it is shut for the rest of the curve (default null: no bound)
residual_setpoint_rad  a number in (0, 0.05] [rad]: the policy's action moves the setpoint of the
                    base's PI instead of being added to its action (the base: a feedback controller):
                    each coupled pair is held at radial + residual_setpoint_rad x gate x action x
                    sign(curvature) (:func:`agents.controllers.residual_env_action`; an action residual
                    is cancelled by the PI's integral within about 0.2 s). Takes no action_offset /
                    action_scale (default null: an action residual)
residual_hold_steps  n in [1, 500]: the policy decides every n env steps and its action is held in
                    between (the base acting on every step; the reward of a decision is the sum
                    over its n steps; default 1). For a setpoint residual: a state change that
                    takes a second, which per-step exploration noise averages out
residual_penalty    w >= 0: the reward of a training step minus w x mean((gate x policy action)^2),
                    the price of using the residual (default 0; training only)
reward_baseline     a non-learned controller of the registry (:func:`reward_baseline_names`, e.g.
                    ``feedback``, ``coupled_eq7``) that acts on the training env's own env kwargs:
                    each step's reward minus what that controller earns on a twin of the episode
                    (the same scenario, plant and draws, copied at every reset), a control
                    variate that takes the scenario's own wear level out of the returns
                    (:class:`agents.controllers.BaselineRewardWrapper`; default null; training
                    only, twice the physics per step)
max_wall_time_s     stop learning after this wall time [s] and save (overridden by ``--max-wall-time-s``)
validation          ``{every_steps: N, scenarios: M}``: every N environment steps (and at the start
                    and the end) the policy is run as the evaluator runs it on M validation scenarios
                    of the envelope (:mod:`agents.validation`), one line appended to ``validation.jsonl``
==================  ==========================================================================

Every run writes into ``<log-folder>/<run-name>/`` (the run name must stay inside the log
folder: ``..`` or an absolute path is a usage error): ``model.zip`` (a self-contained policy
file: the SB3 zip carrying the resolved config and the VecNormalize statistics, see
:mod:`agents.sb3io`), ``config.yaml`` (the resolved section), ``args.yaml``, ``command.txt``,
``train_info.json`` (status, wall time, steps, versions), ``checkpoints/rl_model_<n>_steps.zip``
(self-contained too), ``monitor/`` and ``tb/`` (TensorBoard).

Everything (config keys and values, hyper-parameter values of the algorithm, env kwargs, the
run folder's location) is checked before any folder is created; a bad value exits with code 2
and one line naming the key and its allowed range. An existing run folder is refused unless
``--force``, which replaces only the files listed in :data:`OWNED` (anything else in the folder
stays): the earlier run's files are moved into ``<run>/.previous-run/`` first, deleted when the
new run has saved its model, and moved back if it fails. Ctrl-C and SIGTERM stop the learning
like a wall-time limit: the model (with its statistics) and ``train_info.json`` (status
``interrupted``) are saved, ``--resume <run>/model.zip`` continues; the exit code is then 130
(SIGINT) or 143 (SIGTERM). ``--config`` takes a file or the name of a packaged config
(``ppo_torque``, ``ppo_stiffness``, ``sac_torque``).
"""

from __future__ import annotations

import argparse
import copy
import functools
import inspect
import json
import math
import os
import platform
import shlex
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from agents import sb3io
from irw_gym.cli.common import CONFIG_DIR, ArgumentParser, packaged_file
from irw_gym.cli.outputs import OutputError, atomic_write, check_output_dir, discard, restore, set_aside, write_json

DEFAULT_ENV_ID = "irw_gym/CoupledBogie-v0"
ALLOWED_KEYS = (
    "algo", "policy", "policy_kwargs", "hyperparams", "env_kwargs", "normalize", "n_envs", "vec_env", "num_threads",
    "total_timesteps", "seed", "checkpoint_freq", "torch_threads", "action_offset", "action_scale", "residual_base",
    "residual_curves_only", "residual_flange_fade_m", "residual_flange_ramp_m", "residual_flange_lock",
    "residual_flange_lock_alpha_mrad", "residual_flange_lock_alpha_max_mrad", "residual_penalty",
    "residual_setpoint_rad", "residual_hold_steps",
    "reward_baseline", "max_wall_time_s", "validation",
)
VALIDATION_KEYS = ("every_steps", "scenarios")
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
VEC_ENVS = ("vector", "subproc", "dummy")
#: The files a run writes, relative to its folder: what ``--force`` replaces (nothing else).
OWNED = ("model.zip", "vecnormalize.pkl", "config.yaml", "args.yaml", "command.txt", "train_info.json",
         "checkpoints/rl_model_*_steps.zip", "checkpoints/rl_model_vecnormalize_*_steps.pkl",
         "tb/run_*/events.out.tfevents.*", "monitor/*.monitor.csv", "validation.jsonl")


class ConfigError(ValueError):
    """A bad training configuration (unknown key, bad value): exit code 2."""


@dataclass(frozen=True)
class Hyper:
    """Type and allowed range of one SB3 hyper-parameter (as written in a YAML config)."""

    kind: str  # "int", "float" or "bool"
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    none_ok: bool = False
    words: tuple[str, ...] = ()  # accepted strings; "auto_*" also accepts "auto_<number>"

    def describe(self) -> str:
        if self.kind == "bool":
            text = "true or false"
        else:
            what = "an integer" if self.kind == "int" else "a number"
            text = f"{what} in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]"
        extra = [repr(w.replace("_*", "")) if not w.endswith("_*") else f"'{w[:-2]}_<number>'" for w in self.words]
        extra += ["null"] if self.none_ok else []
        return " or ".join([text] + extra)

    def ok(self, v: Any) -> bool:
        if v is None:
            return self.none_ok
        if isinstance(v, str):
            for w in self.words:
                if w.endswith("_*") and v.startswith(w[:-1]):
                    try:
                        return math.isfinite(float(v[len(w) - 1:]))
                    except ValueError:
                        return False
                if v == w:
                    return True
            return False
        if self.kind == "bool":
            return isinstance(v, bool)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return False
        if self.kind == "int" and not isinstance(v, int):
            return False
        if not math.isfinite(v) or v > self.hi:
            return False
        return v > self.lo if self.lo_open else v >= self.lo


_BIG = 1e9
_COMMON = {"learning_rate": Hyper("float", 0.0, 1.0, lo_open=True), "gamma": Hyper("float", 0.0, 1.0, lo_open=True),
           "use_sde": Hyper("bool"), "sde_sample_freq": Hyper("int", -1, _BIG), "stats_window_size": Hyper("int", 1, 1e6)}
_ON_POLICY = {"n_steps": Hyper("int", 1, 1e8), "gae_lambda": Hyper("float", 0.0, 1.0),
              "ent_coef": Hyper("float", 0.0, 10.0), "vf_coef": Hyper("float", 0.0, 10.0),
              "max_grad_norm": Hyper("float", 0.0, 1e6, lo_open=True), "normalize_advantage": Hyper("bool")}
_OFF_POLICY = {"buffer_size": Hyper("int", 1, _BIG), "learning_starts": Hyper("int", 0, 1e10),
               "batch_size": Hyper("int", 1, 1e7), "tau": Hyper("float", 0.0, 1.0, lo_open=True),
               "train_freq": Hyper("int", 1, 1e7), "gradient_steps": Hyper("int", -1, 1e6),
               "optimize_memory_usage": Hyper("bool")}
#: The known hyper-parameters of each algorithm with their types and ranges (SB3 2.x constructor
#: arguments; others allowed by the constructor are passed on unchecked and validated by a trial
#: construction of the model before any folder is created).
HYPERPARAMS: dict[str, dict[str, Hyper]] = {
    "ppo": {**_COMMON, **_ON_POLICY, "batch_size": Hyper("int", 2, 1e7), "n_epochs": Hyper("int", 1, 10000),
            "clip_range": Hyper("float", 0.0, 10.0, lo_open=True),
            "clip_range_vf": Hyper("float", 0.0, 10.0, lo_open=True, none_ok=True),
            "target_kl": Hyper("float", 0.0, 10.0, lo_open=True, none_ok=True)},
    "a2c": {**_COMMON, **_ON_POLICY, "rms_prop_eps": Hyper("float", 0.0, 1.0, lo_open=True),
            "use_rms_prop": Hyper("bool")},
    "sac": {**_COMMON, **_OFF_POLICY, "ent_coef": Hyper("float", 0.0, 10.0, words=("auto", "auto_*")),
            "target_update_interval": Hyper("int", 1, 1e7), "target_entropy": Hyper("float", words=("auto",)),
            "use_sde_at_warmup": Hyper("bool")},
    "td3": {**_COMMON, **_OFF_POLICY, "policy_delay": Hyper("int", 1, 1000),
            "target_policy_noise": Hyper("float", 0.0, 10.0), "target_noise_clip": Hyper("float", 0.0, 10.0)},
}


def _check_train_freq(where: str, v: Any) -> None:
    if isinstance(v, list) and len(v) == 2 and Hyper("int", 1, 1e7).ok(v[0]) and v[1] in ("step", "episode"):
        return
    if not Hyper("int", 1, 1e7).ok(v):
        raise ConfigError(f"{where}: hyperparams.train_freq must be an integer in [1, 1e+07] or [n, 'step' | 'episode'], "
                          f"got {v!r}")


def check_hyperparams(algo: str, hp: Mapping, where: str) -> None:
    """ConfigError naming the first known hyper-parameter of the wrong type or out of range."""
    table = HYPERPARAMS[algo]
    for k, v in hp.items():
        if k == "train_freq" and algo in ("sac", "td3"):
            _check_train_freq(where, v)
            continue
        spec = table.get(k)
        if spec is not None and not spec.ok(v):
            raise ConfigError(f"{where}: hyperparams.{k} must be {spec.describe()} for {algo}, got {v!r}")


# ------------------------------------------------------------------------------- config ----
def deep_merge(base: Mapping, over: Mapping) -> dict:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_config_path(spec: str | Path) -> Path:
    """A config file path, or the name of a packaged config (``ppo_torque`` -> irw_gym/configs/train/)."""
    p, known = packaged_file(spec, CONFIG_DIR / "train")
    if p is None:
        raise ConfigError(f"config file not found: {Path(spec)} (nor a packaged config of that name; packaged: {known})")
    return p


def load_config(path: str | Path, env_id: str = DEFAULT_ENV_ID) -> dict:
    """The resolved config section for ``env_id`` (``default`` merged with the env id's section)."""
    import yaml

    p = resolve_config_path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"{p}: the top level must be a mapping with 'default:' and env-id sections")
    for key, sec in data.items():
        if key != "default" and "/" not in str(key) and "-v" not in str(key):
            raise ConfigError(f"{p}: unknown top-level key {key!r}; expected 'default' or an env id such as {DEFAULT_ENV_ID!r}")
        if sec is not None and not isinstance(sec, Mapping):
            raise ConfigError(f"{p}: section {key!r} must be a mapping")
    if "default" not in data and env_id not in data:
        raise ConfigError(f"{p}: has neither a 'default:' section nor one for {env_id!r}")
    try:  # an older config's env_kwargs.passive_spring is read as coupling (the same env)
        cfg = sb3io.upgrade_config(deep_merge(data.get("default") or {}, data.get(env_id) or {}), str(p))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    validate_config(cfg, where=str(p))
    return cfg


def _check_int(where: str, key: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
        raise ConfigError(f"{where}: {key} must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def validate_config(cfg: Mapping, where: str = "config") -> None:
    """Raise ConfigError naming the first bad key or value."""
    unknown = sorted(set(cfg) - set(ALLOWED_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {list(ALLOWED_KEYS)}")
    algo = cfg.get("algo")
    if algo not in sb3io.ALGOS:
        raise ConfigError(f"{where}: algo must be one of {list(sb3io.ALGOS)}, got {algo!r}")
    if not isinstance(cfg.get("policy", "MlpPolicy"), str):
        raise ConfigError(f"{where}: policy must be a policy name such as 'MlpPolicy'")
    for key in ("policy_kwargs", "hyperparams", "env_kwargs"):
        if cfg.get(key) is not None and not isinstance(cfg[key], Mapping):
            raise ConfigError(f"{where}: {key} must be a mapping, got {type(cfg[key]).__name__}")
    cls = sb3io.algo_class(algo)
    if cfg.get("policy", "MlpPolicy") not in getattr(cls, "policy_aliases", {"MlpPolicy": None}):
        raise ConfigError(f"{where}: policy must be one of {sorted(cls.policy_aliases)} for {algo}, "
                          f"got {cfg['policy']!r}")
    params = inspect.signature(cls.__init__).parameters
    reserved = {"self", "policy", "env", "policy_kwargs", "seed", "tensorboard_log", "device", "verbose", "_init_setup_model"}
    for k in (cfg.get("hyperparams") or {}):
        if k in reserved or k not in params:
            allowed = sorted(set(params) - reserved)
            raise ConfigError(f"{where}: hyperparams: unknown key {k!r} for {algo}; allowed: {allowed}")
    check_hyperparams(algo, cfg.get("hyperparams") or {}, where)
    act = (cfg.get("policy_kwargs") or {}).get("activation_fn")
    if act is not None and act not in ACTIVATIONS:
        raise ConfigError(f"{where}: policy_kwargs.activation_fn must be one of {list(ACTIVATIONS)}, got {act!r}")
    from irw_gym.envs.steering import CoupledBogieEnv

    env_params = set(inspect.signature(CoupledBogieEnv.__init__).parameters) - {"self"}
    for k in (cfg.get("env_kwargs") or {}):
        if k not in env_params:
            raise ConfigError(f"{where}: env_kwargs: unknown key {k!r}; allowed: {sorted(env_params)}")
    norm = cfg.get("normalize", False)
    if norm not in (False, None, True) and not isinstance(norm, Mapping):
        raise ConfigError(f"{where}: normalize must be false, true or a mapping of {list(NORMALIZE_KEYS)}")
    if isinstance(norm, Mapping):
        bad = sorted(set(norm) - set(NORMALIZE_KEYS))
        if bad:
            raise ConfigError(f"{where}: normalize: unknown key(s) {bad}; allowed: {list(NORMALIZE_KEYS)}")
    if "n_envs" in cfg:
        _check_int(where, "n_envs", cfg["n_envs"], 1, 64)
    if cfg.get("vec_env", "vector") not in VEC_ENVS:
        raise ConfigError(f"{where}: vec_env must be one of {list(VEC_ENVS)}, got {cfg['vec_env']!r}")
    if cfg.get("num_threads") is not None:
        _check_int(where, "num_threads", cfg["num_threads"], 1, 256)
    if "total_timesteps" in cfg:
        _check_int(where, "total_timesteps", cfg["total_timesteps"], 1, 10**10)
    if "seed" in cfg:
        _check_int(where, "seed", cfg["seed"], 0, 2**31 - 1)
    if "checkpoint_freq" in cfg:
        _check_int(where, "checkpoint_freq", cfg["checkpoint_freq"], 0, 10**10)
    if "torch_threads" in cfg:
        _check_int(where, "torch_threads", cfg["torch_threads"], 1, 64)
    off = cfg.get("action_offset", 0.0)
    if isinstance(off, bool) or not isinstance(off, (int, float)) or not (-1.0 <= off <= 1.0):
        raise ConfigError(f"{where}: action_offset must be a number in [-1, 1], got {off!r}")
    sc = cfg.get("action_scale", 1.0)
    if isinstance(sc, bool) or not isinstance(sc, (int, float)) or not (0.0 < sc <= 2.0):
        raise ConfigError(f"{where}: action_scale must be a number in (0, 2], got {sc!r}")
    from agents.registry import residual_base_names

    rb = cfg.get("residual_base")
    if rb is not None and rb not in residual_base_names():
        raise ConfigError(f"{where}: residual_base must be null or one of {residual_base_names()}, got {rb!r}")
    from agents.controllers import ResidualGate, residual_hold_steps, residual_setpoint

    try:
        gate = ResidualGate.from_config(cfg)
        residual_hold_steps(cfg)
        sp = residual_setpoint(cfg)
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    from agents.registry import make_controller

    base = make_controller(rb) if sp is not None or gate.flange_lock_alpha_rad is not None else None
    if sp is not None and not hasattr(base, "set_setpoint"):
        raise ConfigError(f"{where}: residual_setpoint_rad needs a feedback controller as residual_base "
                          f"(one with a PI setpoint), got {rb!r}")
    if gate.flange_lock_alpha_rad is not None and not hasattr(base, "attack_angles"):
        raise ConfigError(f"{where}: residual_flange_lock_alpha_mrad needs a feedback controller as residual_base "
                          f"(its attack-angle estimate), got {rb!r}")
    pen = cfg.get("residual_penalty", 0.0)
    if isinstance(pen, bool) or not isinstance(pen, (int, float)) or not (0.0 <= pen <= 100.0):
        raise ConfigError(f"{where}: residual_penalty must be a number in [0, 100], got {pen!r}")
    if pen and rb is None:
        raise ConfigError(f"{where}: residual_penalty needs a residual_base")
    check_reward_baseline(cfg, where)
    val = cfg.get("validation")
    if val is not None:
        if not isinstance(val, Mapping) or set(val) - set(VALIDATION_KEYS) or "every_steps" not in val:
            raise ConfigError(f"{where}: validation must be null or a mapping with every_steps (and scenarios); "
                              f"allowed keys: {list(VALIDATION_KEYS)}, got {val!r}")
        _check_int(where, "validation.every_steps", val["every_steps"], 1, 10**10)
        _check_int(where, "validation.scenarios", val.get("scenarios", 8), 1, 256)
    mw = cfg.get("max_wall_time_s")
    if mw is not None and (isinstance(mw, bool) or not isinstance(mw, (int, float)) or mw <= 0):
        raise ConfigError(f"{where}: max_wall_time_s must be a positive number of seconds, got {mw!r}")


def reward_baseline_names() -> list[str]:
    """The controllers ``irw-train`` accepts as ``reward_baseline``: the passive presets and the
    residual bases (every non-learned controller that needs no search)."""
    from agents.registry import controller_names, controller_spec, residual_base_names

    return [n for n in controller_names() if controller_spec(n).kind == "passive"] + residual_base_names()


def check_reward_baseline(cfg: Mapping, where: str) -> None:
    """ConfigError unless ``reward_baseline`` is null or a :func:`reward_baseline_names` entry whose
    env kwargs (action mode, coupling, observation mode) the training env has: the twin it drives
    is a copy of that env."""
    name = cfg.get("reward_baseline")
    if name is None:
        return
    allowed = reward_baseline_names()
    if name not in allowed:
        raise ConfigError(f"{where}: reward_baseline must be null or one of {allowed}, got {name!r}")
    from agents.controllers import DEFAULT_ENV_KWARGS
    from agents.registry import make_controller

    env_kwargs = {**DEFAULT_ENV_KWARGS, **dict(cfg.get("env_kwargs") or {})}
    for key, want in make_controller(name).env_kwargs.items():
        if env_kwargs.get(key) != want:
            raise ConfigError(f"{where}: reward_baseline {name!r} needs env_kwargs.{key} = {want!r}, "
                              f"the training env has {env_kwargs.get(key)!r}")


def check_env_kwargs(env_id: str, env_kwargs: Mapping) -> None:
    """Build the env once to validate the kwargs' values (ConfigError on a bad value)."""
    import gymnasium as gym

    import irw_gym  # noqa: F401  (registers the env ids)

    try:
        env = gym.make(env_id, **dict(env_kwargs))
        env.close()
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"env_kwargs: {exc}") from None
    except gym.error.Error as exc:
        raise ConfigError(f"env {env_id!r}: {exc}") from None


# ------------------------------------------------------------------------------- env -------
def _ignore_interrupts_in_worker() -> None:
    """In a SubprocVecEnv worker: leave Ctrl-C / SIGTERM to the main process.

    The main process saves the model and closes the workers in order; a worker that died on
    the same Ctrl-C would make that close fail with EOFError. A worker whose main process is
    gone ends on the closed pipe (SB3's worker loop stops on EOFError).
    """
    import multiprocessing as mp

    if mp.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def residual_options(cfg: Mapping) -> dict[str, Any]:
    """The residual keys of a (validated) config as :func:`wrap_env`'s ``residual`` argument:
    the keyword arguments ``gate``, ``penalty``, ``setpoint_rad`` and ``hold_steps`` of
    :class:`agents.controllers.ResidualWrapper`, and ``reward_baseline`` (a controller name or
    None)."""
    from agents.controllers import ResidualGate, residual_hold_steps, residual_setpoint

    return {"gate": ResidualGate.from_config(cfg), "penalty": float(cfg.get("residual_penalty", 0.0)),
            "setpoint_rad": residual_setpoint(cfg), "hold_steps": residual_hold_steps(cfg),
            "reward_baseline": cfg.get("reward_baseline")}


def make_env(env_id: str, env_kwargs: Mapping, action_offset: float = 0.0, action_scale: float = 1.0,
             residual_base: str | None = None, residual: Mapping | None = None):
    """Module-level env factory (picklable for SubprocVecEnv)."""
    import gymnasium as gym

    import irw_gym  # noqa: F401

    _ignore_interrupts_in_worker()
    return wrap_env(gym.make(env_id, **dict(env_kwargs)), action_offset, action_scale, residual_base, residual)


def wrap_env(env, action_offset: float = 0.0, action_scale: float = 1.0, residual_base: str | None = None,
             residual: Mapping | None = None):
    """The training wrappers of one env: the reward baseline's twin (innermost), then the residual
    base controller (``residual``: the gate and penalty of :func:`residual_options`) or the
    action offset / scale."""
    from agents.registry import make_controller

    residual = dict(residual or {})
    baseline = residual.pop("reward_baseline", None)
    if baseline:
        from agents.controllers import BaselineRewardWrapper

        env = BaselineRewardWrapper(env, make_controller(baseline))
    if residual_base:
        from agents.controllers import ResidualWrapper

        return ResidualWrapper(env, make_controller(residual_base), float(action_offset), float(action_scale),
                               **residual)
    if action_offset or action_scale != 1.0:
        from agents.controllers import ActionOffsetWrapper

        env = ActionOffsetWrapper(env, float(action_offset), float(action_scale))
    return env


def _env_factory(cfg: Mapping):
    return functools.partial(make_env, cfg["env_id"], dict(cfg.get("env_kwargs") or {}),
                             float(cfg.get("action_offset", 0.0)), float(cfg.get("action_scale", 1.0)),
                             cfg.get("residual_base"), residual_options(cfg))


def _wrap_sub_env(env, index: int, action_offset: float, action_scale: float, residual_base: str | None,
                  seed: int | None, monitor_dir: str | None, residual: Mapping | None = None):
    """Sub-env ``index`` of the vector env as make_vec_env builds env ``index``: the training
    wrappers, its action space seeded with seed + index, SB3's Monitor (``<monitor_dir>/<index>``)."""
    from stable_baselines3.common.monitor import Monitor

    env = wrap_env(env, action_offset, action_scale, residual_base, residual)
    if seed is not None:
        env.action_space.seed(seed + index)
    if monitor_dir is not None:
        os.makedirs(monitor_dir, exist_ok=True)
    return Monitor(env, filename=os.path.join(monitor_dir, str(index)) if monitor_dir is not None else None)


def make_vector_env(cfg: Mapping, n_envs: int, seed: int | None = None, monitor_dir: str | None = None):
    """The ``vector`` training env: ``gymnasium.make_vec(env_id, vectorization_mode="vector_entry_point")``
    (the env's own vector env, SAME_STEP autoreset) behind SB3's VecEnv interface, each sub-env
    wrapped and monitored as :func:`stable_baselines3.common.env_util.make_vec_env` does;
    seeded with ``seed`` (sub-env i: seed + i) at the first reset."""
    import gymnasium as gym

    import irw_gym  # noqa: F401  (registers the env ids)
    from irw_gym.envs.sb3 import SB3VecEnv

    wrapper = functools.partial(_wrap_sub_env, action_offset=float(cfg.get("action_offset", 0.0)),
                                action_scale=float(cfg.get("action_scale", 1.0)),
                                residual_base=cfg.get("residual_base"), seed=seed, monitor_dir=monitor_dir,
                                residual=residual_options(cfg))
    vec = gym.make_vec(cfg["env_id"], num_envs=n_envs, vectorization_mode="vector_entry_point",
                       autoreset_mode="SameStep", num_threads=cfg.get("num_threads"), env_wrapper=wrapper,
                       **dict(cfg.get("env_kwargs") or {}))
    venv = SB3VecEnv(vec)
    venv.seed(seed)
    return venv


def _policy_kwargs(cfg: Mapping) -> dict:
    pk = dict(cfg.get("policy_kwargs") or {})
    if "activation_fn" in pk:
        import torch.nn as nn

        pk["activation_fn"] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}[pk["activation_fn"]]
    if "net_arch" in pk and isinstance(pk["net_arch"], list):
        pk["net_arch"] = list(pk["net_arch"])
    return pk


def trial_construction(cfg: Mapping) -> None:
    """Build the algorithm once on one env (no files) so that values SB3 rejects are a ConfigError
    before any folder exists (replay buffers are built small: their size is checked by the table)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    hp = dict(cfg.get("hyperparams") or {})
    if "buffer_size" in hp:
        hp["buffer_size"] = min(int(hp["buffer_size"]), 1000)
    venv = DummyVecEnv([_env_factory(cfg)])
    try:
        sb3io.algo_class(cfg["algo"])(cfg.get("policy", "MlpPolicy"), venv, policy_kwargs=_policy_kwargs(cfg),
                                      device="cpu", seed=0, verbose=0, **hp)
    except (ValueError, TypeError, AssertionError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"hyperparams / policy_kwargs rejected by {cfg['algo']}: {msg}") from None
    finally:
        venv.close()


# ------------------------------------------------------------------------------- CLI -------
def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="irw-train", description=__doc__.split("\n\n")[0],
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--config", required=True,
                   help="YAML config file, or the name of a packaged one (ppo_torque, ppo_stiffness, sac_torque)")
    p.add_argument("--env", default=DEFAULT_ENV_ID, help="env id (selects the config section)")
    p.add_argument("--total-timesteps", type=int, default=None, help="environment steps to train in this run")
    p.add_argument("--log-folder", type=Path, default=Path("logs/train"), help="parent folder of the run folder")
    p.add_argument("--run-name", default=None, help="run folder name inside --log-folder (default: <config stem>_s<seed>)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the config's, else 0)")
    p.add_argument("--n-envs", type=int, default=None,
                   help="number of environments (default: the config's), stepped together by the config's vec_env "
                        "(default 'vector': one process, physics on a thread per core)")
    p.add_argument("--resume", type=Path, default=None, help="continue from this policy file (checkpoint or model.zip)")
    p.add_argument("--force", action="store_true", help="replace this tool's files of an earlier run in the run folder")
    p.add_argument("--max-wall-time-s", type=float, default=None,
                   help="stop learning after this wall time [s] and save the model (default: the config's, else none)")
    p.add_argument("--no-progress-bar", action="store_true", help="no tqdm/rich progress bar")
    p.add_argument("--verbose", type=int, default=0, choices=[0, 1, 2])
    return p


def _fail(msg: str) -> int:
    print(f"irw-train: error: {msg}", file=sys.stderr)
    return 2


def run_folder(log_folder: Path, run_name: str) -> Path:
    """``log_folder / run_name``, refused (ConfigError) unless it lies strictly inside ``log_folder``."""
    if not run_name or Path(run_name).is_absolute():
        raise ConfigError(f"--run-name {run_name!r} must be a relative name inside --log-folder {log_folder}")
    base = log_folder.absolute().resolve()
    run_dir = (log_folder / run_name).absolute().resolve()
    if run_dir == base or not run_dir.is_relative_to(base):
        raise ConfigError(f"--run-name {run_name!r} leaves the log folder {log_folder}: give a name inside it "
                          "(no '..', not '.')")
    return log_folder / run_name


def prepare(args, argv_list) -> tuple[dict, Path, "sb3io.PolicyFile | None"]:
    """Resolve and check everything (ConfigError / OutputError / PolicyLoadError) without writing."""
    sb3io.require_train_extra("irw-train")
    cfg = load_config(args.config, args.env)
    if args.seed is not None:
        cfg["seed"] = _check_int("--seed", "seed", args.seed, 0, 2**31 - 1)
    if args.n_envs is not None:
        cfg["n_envs"] = _check_int("--n-envs", "n_envs", args.n_envs, 1, 64)
    if args.total_timesteps is not None:
        cfg["total_timesteps"] = _check_int("--total-timesteps", "total_timesteps", args.total_timesteps, 1, 10**10)
    if args.max_wall_time_s is not None:
        if not (math.isfinite(args.max_wall_time_s) and args.max_wall_time_s > 0):
            raise ConfigError(f"--max-wall-time-s must be a number of seconds in (0, inf), got {args.max_wall_time_s!r}")
        cfg["max_wall_time_s"] = float(args.max_wall_time_s)
    cfg.setdefault("seed", 0)
    cfg.setdefault("n_envs", 1)
    cfg.setdefault("total_timesteps", 100_000)
    cfg.setdefault("policy", "MlpPolicy")
    cfg.setdefault("checkpoint_freq", 0)
    cfg.setdefault("torch_threads", 1)
    cfg.setdefault("vec_env", "vector")
    cfg["env_id"] = args.env
    check_env_kwargs(args.env, cfg.get("env_kwargs") or {})
    if cfg["vec_env"] == "vector":
        import gymnasium as gym

        if gym.spec(args.env).vector_entry_point is None:
            raise ConfigError(f"vec_env 'vector': env {args.env!r} has no vector env of its own; use vec_env 'dummy' "
                              "or 'subproc'")
    run_name = args.run_name if args.run_name is not None else f"{Path(args.config).stem}_s{cfg['seed']}"
    run_dir = run_folder(args.log_folder, run_name)
    resume = None
    if args.resume is not None:
        if not Path(args.resume).is_file():
            raise ConfigError(f"--resume: model file not found: {args.resume}")
        resume = sb3io.read_policy_file(args.resume)
        if resume.config.get("algo") != cfg["algo"]:
            raise ConfigError(f"--resume {args.resume}: a {resume.config.get('algo')} policy, the config trains "
                              f"{cfg['algo']}")
        if args.force and Path(args.resume).absolute().resolve().is_relative_to(run_dir.absolute().resolve()):
            raise ConfigError(f"--resume {args.resume} lies inside the run folder {run_dir} whose files --force "
                              "replaces; use another --run-name")
    check_output_dir(run_dir, OWNED, args.force, "--run-name")
    trial_construction(cfg)
    return cfg, run_dir, resume


def main(argv: list[str] | None = None) -> int:
    argv_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv_list)
    try:
        cfg, run_dir, resume = prepare(args, argv_list)
    except (ConfigError, OutputError, sb3io.PolicyLoadError, sb3io.MissingExtraError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail("interrupted before training started; nothing was written")
    backup = set_aside(run_dir, OWNED) if args.force else None
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        code = train(cfg, run_dir, args, argv_list, resume)
    except BaseException:
        if backup is not None:  # the earlier run's files come back: a failed run destroys nothing
            restore(backup, run_dir, OWNED)
            print(f"irw-train: the run failed; the earlier run's files in {run_dir} are restored", file=sys.stderr)
        raise
    discard(backup)
    return code


def _write_run_files(cfg: dict, run_dir: Path, args, argv_list) -> None:
    import yaml

    atomic_write(run_dir / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
    arg_doc = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    atomic_write(run_dir / "args.yaml", yaml.safe_dump(arg_doc, sort_keys=False))
    cmd = shlex.join(["irw-train"] + list(argv_list))
    atomic_write(run_dir / "command.txt",
                 f"{cmd}\n# cwd: {os.getcwd()}\n# python: {sys.executable} -m agents.train {shlex.join(argv_list)}\n")


class _Interrupt:
    """Turns SIGINT and SIGTERM into KeyboardInterrupt during learning, remembering which came."""

    def __init__(self):
        self.signum: int | None = None
        self._old = {}

    def _handler(self, signum, frame):
        self.signum = signum
        raise KeyboardInterrupt

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, h in self._old.items():
            signal.signal(sig, h)
        return False

    @staticmethod
    def hold():
        """Ignore both signals (while saving); returns the previous handlers for :meth:`release`."""
        return {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}

    @staticmethod
    def release(old):
        for sig, h in old.items():
            signal.signal(sig, h)


def predecessor_run(run_dir: Path) -> Path | None:
    """The run folder that a run continued (``--resume <run>/model.zip``, recorded as
    ``resumed_from`` in its train_info.json), if that is a run folder with a validation record
    (``validation.jsonl``); the path as recorded, relative to where the training ran."""
    info = Path(run_dir) / "train_info.json"
    src = json.loads(info.read_text()).get("resumed_from") if info.is_file() else None
    return Path(src).parent if src and (Path(src).parent / "validation.jsonl").is_file() else None


def train(cfg: dict, run_dir: Path, args, argv_list, resume: "sb3io.PolicyFile | None" = None) -> int:
    import torch

    torch.set_num_threads(int(cfg["torch_threads"]))
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    _write_run_files(cfg, run_dir, args, argv_list)
    n_envs = int(cfg["n_envs"])
    vec_cls = SubprocVecEnv if (cfg["vec_env"] == "subproc" and n_envs > 1) else DummyVecEnv
    algo_cls = sb3io.algo_class(cfg["algo"])
    hp = dict(cfg.get("hyperparams") or {})
    norm = cfg.get("normalize", False)
    tb = str(run_dir / "tb")
    t0 = time.time()
    status, signum, venv, model, callbacks = "finished", None, None, None, []
    with _Interrupt() as intr:
        try:
            if cfg["vec_env"] == "vector":
                venv = make_vector_env(cfg, n_envs, seed=int(cfg["seed"]), monitor_dir=str(run_dir / "monitor"))
            else:
                venv = make_vec_env(_env_factory(cfg), n_envs=n_envs, seed=int(cfg["seed"]), vec_env_cls=vec_cls,
                                    monitor_dir=str(run_dir / "monitor"))
            if norm:
                nk = dict(norm) if isinstance(norm, Mapping) else {}
                nk.setdefault("gamma", hp.get("gamma", 0.99))
                venv = VecNormalize(venv, **nk)
                if resume is not None and resume.normalization is not None:
                    sb3io.apply_normalization(resume.normalization, venv)
            if resume is not None:
                model = algo_cls.load(str(resume.path), env=venv, device="cpu", tensorboard_log=tb, seed=int(cfg["seed"]))
            else:
                model = algo_cls(cfg["policy"], venv, policy_kwargs=_policy_kwargs(cfg), seed=int(cfg["seed"]),
                                 tensorboard_log=tb, device="cpu", verbose=args.verbose, **hp)
            if int(cfg["checkpoint_freq"]) > 0:
                callbacks.append(PolicyCheckpoint(max(int(cfg["checkpoint_freq"]) // n_envs, 1), run_dir / "checkpoints",
                                                  cfg, venv if norm else None))
            if cfg.get("validation"):
                from agents.validation import ValidationCallback

                callbacks.append(ValidationCallback(int(cfg["validation"]["every_steps"]), run_dir / "validation.jsonl",
                                                    cfg, venv if norm else None,
                                                    n_scenarios=int(cfg["validation"].get("scenarios", 8))))
            if cfg.get("max_wall_time_s"):
                callbacks.append(WallTimeLimit(float(cfg["max_wall_time_s"])))
            model.learn(total_timesteps=int(cfg["total_timesteps"]), callback=CallbackList(callbacks),
                        progress_bar=not args.no_progress_bar, reset_num_timesteps=resume is None, tb_log_name="run")
        except KeyboardInterrupt:
            status, signum = "interrupted", intr.signum or signal.SIGINT
    held = _Interrupt.hold()  # a second Ctrl-C must not cut the save short
    try:
        wall = time.time() - t0
        if any(getattr(c, "hit", False) for c in callbacks):
            status = "wall-time limit"
        if model is None:  # interrupted while the envs were being built: nothing to save
            if venv is not None:
                _close_quietly(venv)
            print("irw-train: interrupted before learning started; no model saved", file=sys.stderr)
            return 128 + int(signum)
        sb3io.save_policy(model, run_dir / "model.zip", cfg, venv if norm else None)
        import gymnasium
        import stable_baselines3

        info = {
            "status": status, "wall_time_s": round(wall, 1), "num_timesteps": int(model.num_timesteps),
            "seed": int(cfg["seed"]), "algo": cfg["algo"], "env_id": cfg["env_id"],
            "resumed_from": str(args.resume) if args.resume else None,
            "signal": signal.Signals(signum).name if signum else None,
            "versions": {"python": platform.python_version(), "stable_baselines3": stable_baselines3.__version__,
                         "torch": torch.__version__, "gymnasium": gymnasium.__version__},
        }
        write_json(run_dir / "train_info.json", info)
        _close_quietly(venv)
    finally:
        _Interrupt.release(held)
    print(f"irw-train: {status}: {model.num_timesteps} steps in {wall:.0f} s; model and config in {run_dir}"
          + (f" (resume with --resume {run_dir / 'model.zip'})" if status == "interrupted" else ""))
    if status == "interrupted":
        return 128 + int(signum)
    return 0


def _close_quietly(venv, reply_timeout_s: float = 3.0) -> None:
    """Close the vec env after an interrupt, without hanging and without a traceback.

    An interrupt inside SubprocVecEnv.step_wait leaves it ``waiting`` with some replies already
    read: its close() would wait for those forever. The pending replies are drained with a
    timeout first; a worker that is already gone is not an error at this point.
    """
    inner = venv
    while hasattr(inner, "venv"):
        inner = inner.venv
    if getattr(inner, "waiting", False) and hasattr(inner, "remotes"):
        for remote in inner.remotes:
            try:
                if remote.poll(reply_timeout_s):
                    remote.recv()
            except (EOFError, OSError):
                pass
        inner.waiting = False
    try:
        venv.close()
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass


def _callback_classes():
    from stable_baselines3.common.callbacks import BaseCallback

    class _WallTimeLimit(BaseCallback):
        """Stops ``learn`` once ``limit_s`` of wall time have passed (checked every step)."""

        def __init__(self, limit_s: float):
            super().__init__()
            self.limit_s = float(limit_s)
            self.hit = False
            self._t0 = None

        def _on_training_start(self) -> None:
            self._t0 = time.time()

        def _on_step(self) -> bool:
            if time.time() - self._t0 >= self.limit_s:
                self.hit = True
                return False
            return True

    class _PolicyCheckpoint(BaseCallback):
        """Every ``save_freq`` calls: ``<path>/rl_model_<steps>_steps.zip``, a self-contained policy file."""

        def __init__(self, save_freq: int, path: Path, config: Mapping, vec_normalize=None):
            super().__init__()
            self.save_freq, self.path, self.config, self.vec_normalize = int(save_freq), Path(path), config, vec_normalize

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                sb3io.save_policy(self.model, self.path / f"rl_model_{self.num_timesteps}_steps.zip", self.config,
                                  self.vec_normalize)
            return True

    return _WallTimeLimit, _PolicyCheckpoint


def WallTimeLimit(limit_s: float):  # noqa: N802 - a class factory (SB3 imported lazily)
    return _callback_classes()[0](limit_s)


def PolicyCheckpoint(save_freq: int, path: Path, config: Mapping, vec_normalize=None):  # noqa: N802
    return _callback_classes()[1](save_freq, path, config, vec_normalize)


if __name__ == "__main__":
    sys.exit(main())
