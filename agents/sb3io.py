"""The one SB3 I/O module of ``irw-train`` and ``irw-eval``: algorithms, policy files, the policy's action.

* :data:`ALGOS` -- the algorithms by config name; :func:`algo_class` imports one.
* **Self-contained policy files.** A policy file is a regular SB3 zip (``PPO.load`` reads it
  unchanged) that also carries everything needed to act as trained, in two members that SB3's
  loader ignores (it reads ``data`` and the ``*.pth`` members only):

  ``irw_gym/config.yaml``
      the resolved training config (``algo``, ``env_kwargs``, ``residual_base``,
      ``action_offset``, ``action_scale``, ``normalize``, ...), as ``irw-train`` wrote it;
  ``irw_gym/vecnormalize.json``
      the VecNormalize statistics as plain numbers (no pickle): running mean, variance and
      count of the observations and of the returns, ``clip_obs``, ``clip_reward``,
      ``epsilon``, ``gamma``, ``norm_obs``, ``norm_reward`` (absent when the run did not
      normalise).

  :func:`save_policy` writes such a file (atomically), :func:`read_policy_file` reads one.
  Files of the older layout, with the parts beside the zip (``<stem>.yaml``, ``config.yaml``
  or ``../config.yaml``; ``<stem>_vecnormalize.pkl``, ``vecnormalize.pkl`` or, for SB3
  checkpoints, ``<prefix>_vecnormalize_<n>_steps.pkl``), are still read. A part that is
  needed and found neither inside nor beside is a :class:`PolicyLoadError` naming the file:
  a policy is never run with another normalisation or action structure than it was trained
  with.
* :func:`upgrade_config` -- reads an older config's ``env_kwargs.passive_spring`` (the env's
  deprecated alias) as ``coupling`` (true -> ``coupled_eq7``, false -> ``single_axle``), so that
  older policy files and training configs act exactly as before; :func:`read_policy_file`
  and ``irw-train`` apply it.
* :func:`residual_action` -- the one formula from a policy's action to the env's action:
  ``clip(base + offset + scale x policy action, -1, 1)`` (base 0 without a residual base).

SB3 and torch are imported only when a model is loaded or saved; without them
:class:`MissingExtraError` says which extra to install.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "a2c": "A2C"}
MEMBER_CONFIG = "irw_gym/config.yaml"
MEMBER_VECNORMALIZE = "irw_gym/vecnormalize.json"
NORMALIZATION_FORMAT = 1
TRAIN_EXTRA_HINT = 'pip install "irw_gym[train]"'


class PolicyLoadError(ValueError):
    """A policy file that is missing, unreadable, incomplete or inconsistent (CLIs exit with code 2)."""


class MissingExtraError(ImportError):
    """An optional dependency group is not installed; the message names the extra to install."""


def require_train_extra(what: str) -> None:
    """MissingExtraError (one line, naming the extra) unless SB3 and torch are importable."""
    for mod in ("stable_baselines3", "torch"):
        try:
            __import__(mod)
        except ImportError:
            raise MissingExtraError(f"{what} needs the 'train' extra ({mod} is not installed): "
                                    f"{TRAIN_EXTRA_HINT}") from None


def algo_class(name: str):
    """The SB3 class of an algorithm name of :data:`ALGOS`."""
    if name not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {name!r}")
    require_train_extra(f"algorithm {name!r}")
    import stable_baselines3 as sb3

    return getattr(sb3, ALGOS[name])


def residual_action(policy_action, base_action=None, offset: float = 0.0, scale: float = 1.0) -> np.ndarray:
    """env action = clip(base + offset + scale x policy action, -1, 1) [float64]; base = 0 if None."""
    a = np.asarray(policy_action, dtype=np.float64)
    base = 0.0 if base_action is None else np.asarray(base_action, dtype=np.float64)
    return np.clip(base + offset + scale * a, -1.0, 1.0)


#: The env's deprecated ``passive_spring`` alias -> its ``coupling`` value.
PASSIVE_SPRING_COUPLING = {True: "coupled_eq7", False: "single_axle"}


def upgrade_config(config: Mapping, where: str = "config") -> dict:
    """``config`` with ``env_kwargs.passive_spring`` replaced in place by ``coupling`` (the same
    env); ValueError naming ``where`` if the two are given and disagree or the flag is no bool."""
    out = dict(config)
    ek = out.get("env_kwargs")
    if not isinstance(ek, Mapping) or "passive_spring" not in ek:
        return out
    flag = ek["passive_spring"]
    if not isinstance(flag, bool):
        raise ValueError(f"{where}: env_kwargs.passive_spring must be true or false, got {flag!r}")
    coupling = PASSIVE_SPRING_COUPLING[flag]
    if ek.get("coupling", coupling) != coupling:
        raise ValueError(f"{where}: env_kwargs.coupling = {ek['coupling']!r} and the deprecated passive_spring = "
                         f"{flag} disagree: give coupling only")
    out["env_kwargs"] = {("coupling" if k == "passive_spring" else k): (coupling if k == "passive_spring" else v)
                         for k, v in ek.items() if k != "coupling"}
    return out


# ------------------------------------------------------------------------------ normalisation
def normalization_of(vec_normalize) -> dict:
    """The statistics of a VecNormalize wrapper as a plain JSON-able dict."""
    def rms(r):
        return {"mean": np.asarray(r.mean, dtype=np.float64).tolist(), "var": np.asarray(r.var, dtype=np.float64).tolist(),
                "count": float(r.count)}

    return {"format": NORMALIZATION_FORMAT, "norm_obs": bool(vec_normalize.norm_obs),
            "norm_reward": bool(vec_normalize.norm_reward), "clip_obs": float(vec_normalize.clip_obs),
            "clip_reward": float(vec_normalize.clip_reward), "epsilon": float(vec_normalize.epsilon),
            "gamma": float(vec_normalize.gamma), "obs_rms": rms(vec_normalize.obs_rms),
            "ret_rms": rms(vec_normalize.ret_rms)}


def apply_normalization(stats: Mapping, vec_normalize) -> None:
    """Load ``stats`` (:func:`normalization_of`) into a VecNormalize wrapper (to resume training)."""
    for key, r in (("obs_rms", vec_normalize.obs_rms), ("ret_rms", vec_normalize.ret_rms)):
        r.mean = np.asarray(stats[key]["mean"], dtype=np.float64).reshape(np.shape(r.mean))
        r.var = np.asarray(stats[key]["var"], dtype=np.float64).reshape(np.shape(r.var))
        r.count = float(stats[key]["count"])


def normalize_observation(obs: np.ndarray, stats: Mapping | None) -> np.ndarray:
    """VecNormalize's observation normalisation: clip((obs - mean) / sqrt(var + eps), +-clip_obs)."""
    if stats is None or not stats.get("norm_obs", True):
        return obs
    mean, var = stats["_obs_mean"], stats["_obs_var"]
    return np.clip((obs - mean) / np.sqrt(var + stats["epsilon"]), -stats["clip_obs"], stats["clip_obs"]).astype(np.float32)


def _prepared(stats: Mapping) -> dict:
    out = dict(stats)
    out["_obs_mean"] = np.asarray(stats["obs_rms"]["mean"], dtype=np.float64)
    out["_obs_var"] = np.asarray(stats["obs_rms"]["var"], dtype=np.float64)
    return out


# ------------------------------------------------------------------------------ files -----
def _stem(model_path: Path) -> str:
    return model_path.name[:-4] if model_path.name.endswith(".zip") else model_path.name


def find_config(model_path: str | Path) -> Path | None:
    """The resolved training config beside a model (older layout): ``<stem>.yaml``, ``config.yaml``
    or, for checkpoints, ``../config.yaml``."""
    p = Path(model_path)
    for c in (p.with_name(f"{_stem(p)}.yaml"), p.with_name("config.yaml"), p.parent.parent / "config.yaml"):
        if c.is_file():
            return c
    return None


def find_vecnormalize(model_path: str | Path) -> Path | None:
    """The VecNormalize pickle beside a model (older layout): ``<prefix>_vecnormalize_<n>_steps.pkl``
    for an SB3 checkpoint ``<prefix>_<n>_steps.zip``, else ``<stem>_vecnormalize.pkl`` or ``vecnormalize.pkl``."""
    p = Path(model_path)
    stem = _stem(p)
    cands = []
    parts = stem.rsplit("_", 2)
    if stem.endswith("_steps") and len(parts) == 3 and parts[1].isdigit():
        cands.append(p.with_name(f"{parts[0]}_vecnormalize_{parts[1]}_steps.pkl"))
    cands += [p.with_name(f"{stem}_vecnormalize.pkl"), p.with_name("vecnormalize.pkl")]
    return next((c for c in cands if c.is_file()), None)


def _yaml_mapping(text: str, where: str) -> dict:
    import yaml

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise PolicyLoadError(f"{where}: not valid YAML ({exc})") from None
    if not isinstance(data, Mapping):
        raise PolicyLoadError(f"{where}: expected the resolved training config (a mapping)")
    return dict(data)


def _normalization_from_pickle(path: Path) -> dict:
    try:
        with path.open("rb") as fh:
            vec = pickle.load(fh)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad file
        raise PolicyLoadError(f"VecNormalize statistics {path} are unreadable ({type(exc).__name__}: {exc})") from None
    if not hasattr(vec, "obs_rms"):
        raise PolicyLoadError(f"{path} does not hold VecNormalize statistics")
    return normalization_of(vec)


def _check_normalization(stats: Any, where: str) -> dict:
    try:
        ok = (isinstance(stats, Mapping) and stats.get("format") == NORMALIZATION_FORMAT
              and len(stats["obs_rms"]["mean"]) == len(stats["obs_rms"]["var"])
              and all(math.isfinite(float(stats[k])) for k in ("clip_obs", "epsilon")))
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        raise PolicyLoadError(f"{where}: not VecNormalize statistics of format {NORMALIZATION_FORMAT}")
    return dict(stats)


@dataclass
class PolicyFile:
    """The parts of a policy file: the zip, its training config and normalisation statistics."""

    path: Path
    config: dict
    normalization: dict | None
    sources: dict = field(default_factory=dict)  # where each part came from ("embedded" or a path)

    @property
    def needs_normalization(self) -> bool:
        norm = self.config.get("normalize")
        return bool(norm) and (not isinstance(norm, Mapping) or norm.get("norm_obs", True))


def _open_zip(p: Path) -> dict[str, bytes]:
    """The irw_gym members of an SB3 zip; PolicyLoadError if it is not a sound SB3 zip."""
    if not p.is_file():
        raise PolicyLoadError(f"policy file not found: {p}")
    if not zipfile.is_zipfile(p):
        raise PolicyLoadError(f"policy file {p} is not an SB3 model zip (corrupted or wrong file)")
    try:
        with zipfile.ZipFile(p) as zf:
            names = zf.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise PolicyLoadError(f"policy file {p} is not an SB3 model zip (no 'data'/'policy.pth' inside)")
            bad = zf.testzip()
            if bad is not None:
                raise PolicyLoadError(f"policy file {p} is corrupted (bad CRC in {bad!r})")
            return {n: zf.read(n) for n in (MEMBER_CONFIG, MEMBER_VECNORMALIZE) if n in names}
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise PolicyLoadError(f"policy file {p} is corrupted ({exc})") from None


def read_policy_file(path: str | Path) -> PolicyFile:
    """Read a policy file's config and normalisation (embedded, else beside it); check completeness.

    A folder means its ``model.zip``. Raises PolicyLoadError naming the file when the zip is
    missing or broken, when no training config is found, or when the config says the policy
    was trained with observation normalisation and no statistics are found.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "model.zip"
    members = _open_zip(p)
    sources = {}
    if MEMBER_CONFIG in members:
        config = _yaml_mapping(members[MEMBER_CONFIG].decode(), f"{p} ({MEMBER_CONFIG})")
        sources["config"] = "embedded"
    else:
        c = find_config(p)
        if c is None:
            raise PolicyLoadError(f"policy file {p} is incomplete: it carries no training config ({MEMBER_CONFIG}) "
                                  f"and none lies beside it ({_stem(p)}.yaml, config.yaml, ../config.yaml)")
        config = _yaml_mapping(c.read_text(), str(c))
        sources["config"] = str(c)
    try:
        config = upgrade_config(config, f"policy file {p}")
    except ValueError as exc:
        raise PolicyLoadError(str(exc)) from None
    stats = None
    if MEMBER_VECNORMALIZE in members:
        try:
            raw = json.loads(members[MEMBER_VECNORMALIZE].decode())
        except ValueError as exc:
            raise PolicyLoadError(f"{p} ({MEMBER_VECNORMALIZE}): not valid JSON ({exc})") from None
        stats = _check_normalization(raw, f"{p} ({MEMBER_VECNORMALIZE})")
        sources["normalization"] = "embedded"
    else:
        vn = find_vecnormalize(p)
        if vn is not None:
            stats = _normalization_from_pickle(vn)
            sources["normalization"] = str(vn)
    pf = PolicyFile(p, config, stats, sources)
    if pf.needs_normalization and stats is None:
        raise PolicyLoadError(f"policy file {p} is incomplete: it was trained with VecNormalize but carries no "
                              f"statistics ({MEMBER_VECNORMALIZE}) and none lie beside it "
                              f"({_stem(p)}_vecnormalize.pkl or vecnormalize.pkl)")
    algo = config.get("algo")
    if algo not in ALGOS:
        raise PolicyLoadError(f"policy file {p}: its config names algo {algo!r}; known: {list(ALGOS)}")
    return pf


def load_model(pf: PolicyFile):
    """The SB3 model of a policy file (CPU, one torch thread); PolicyLoadError if it does not load or fit."""
    require_train_extra(f"the learned policy {pf.path}")
    import torch

    torch.set_num_threads(1)
    try:
        model = algo_class(pf.config["algo"]).load(str(pf.path), device="cpu")
    except Exception as exc:  # noqa: BLE001 - reported with the file name
        raise PolicyLoadError(f"could not load policy {pf.path} as {pf.config['algo']}: {type(exc).__name__}: {exc}") from None
    if pf.normalization is not None:
        shape = (len(pf.normalization["obs_rms"]["mean"]),)
        if shape != tuple(model.observation_space.shape):
            raise PolicyLoadError(f"{pf.path}: normalisation statistics of shape {shape} do not fit the policy's "
                                  f"observation {model.observation_space.shape}")
    return model


def prepared_normalization(pf: PolicyFile) -> dict | None:
    """The policy file's statistics with numpy arrays ready for :func:`normalize_observation`."""
    return None if pf.normalization is None else _prepared(pf.normalization)


def embed(zip_path: str | Path, config: Mapping, normalization: Mapping | None) -> None:
    """Write (or replace) the config and normalisation members of an SB3 zip, in place."""
    import yaml

    zip_path = Path(zip_path)
    with zipfile.ZipFile(zip_path) as zf:
        keep = [(info, zf.read(info)) for info in zf.infolist() if info.filename not in (MEMBER_CONFIG, MEMBER_VECNORMALIZE)]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as out:
        for info, data in keep:
            out.writestr(info, data)
        out.writestr(MEMBER_CONFIG, yaml.safe_dump(dict(config), sort_keys=False))
        if normalization is not None:
            out.writestr(MEMBER_VECNORMALIZE, json.dumps(dict(normalization), indent=1, allow_nan=False))
    zip_path.write_bytes(buf.getvalue())


def save_policy(model, path: str | Path, config: Mapping, vec_normalize=None) -> Path:
    """Save ``model`` as a self-contained policy file (SB3 zip + config + statistics), atomically."""
    from irw_gym.cli.outputs import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        model.save(str(tmp))
        embed(tmp, config, normalization_of(vec_normalize) if vec_normalize is not None else None)
    return path


def pack(path: str | Path) -> PolicyFile:
    """Make a policy file of the older layout self-contained: embed the config and statistics
    found beside it into the zip (atomically). The files beside it can then be removed. An
    embedded older config is rewritten as read (:func:`upgrade_config`); the other members
    are copied unchanged."""
    from irw_gym.cli.outputs import atomic_path

    pf = read_policy_file(path)
    with atomic_path(pf.path) as tmp:
        tmp.write_bytes(pf.path.read_bytes())
        embed(tmp, pf.config, pf.normalization)
    return read_policy_file(pf.path)


def main(argv=None) -> int:
    """``python -m agents.sb3io pack MODEL.zip [...]``: embed the parts beside each zip into it
    (and rewrite an older embedded config as :func:`upgrade_config` reads it)."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m agents.sb3io", description=main.__doc__)
    ap.add_argument("command", choices=["pack"])
    ap.add_argument("paths", nargs="+", type=Path)
    args = ap.parse_args(argv)
    for p in args.paths:
        try:
            pf = pack(p)
        except PolicyLoadError as exc:
            print(f"sb3io: error: {exc}", file=sys.stderr)
            return 2
        print(f"sb3io: {pf.path}: config and {'statistics' if pf.normalization else 'no statistics'} embedded")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
