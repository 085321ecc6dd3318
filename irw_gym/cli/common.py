"""What the command-line tools share: the parser (one-line errors, ``--version``), range-checked
argument types (argparse exits with 2), the packaged configuration folder and the train length
used to check scenarios before any simulation."""

from __future__ import annotations

import argparse
import functools
import math
import re
from pathlib import Path

#: The YAML configurations shipped inside the package (``configs/`` at the top of the
#: repository is a link to this folder): ``eval/`` suites, ``train/`` configs, ``scenarios/``.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"


def packaged_file(spec, folder: Path) -> tuple[Path | None, list[str]]:
    """A YAML file given as a path or as the name of a packaged one in ``folder``
    (``ppo_torque`` -> ``folder/ppo_torque.yaml``): (the path, or None when neither exists; the
    packaged names, for the caller's error message)."""
    p = Path(spec)
    if p.is_file():
        return p, []
    cand = folder / f"{spec}.yaml"
    if cand.is_file():
        return cand, []
    return None, sorted(f.stem for f in folder.glob("*.yaml")) if folder.is_dir() else []


def version_string() -> str:
    from irw_gym import __version__

    return __version__


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a ``--version`` flag and errors on one line (``prog: error: ...``, exit 2)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("--version", action="version", version=f"%(prog)s {version_string()}")

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def flag_names(message: str, fields) -> str:
    """``message`` with each compound field name (``tangent_m``) replaced by its flag (``--tangent-m``).

    One-word names (``track``) are left alone: they are also ordinary words of the messages."""
    for f in sorted((f for f in fields if "_" in f), key=len, reverse=True):
        message = re.sub(rf"\b{re.escape(f)}\b", "--" + f.replace("_", "-"), message)
    return message


@functools.lru_cache(maxsize=8)
def _train_length(params, vehicle: str) -> float:
    from irw_gym.physics.vehicles import vehicle_layout

    return float(vehicle_layout(vehicle, params).length_m)


def train_length_m(params=None, vehicle: str | None = None) -> float:
    """Length [m] of the train ``vehicle`` (a registered name; default: the default vehicle) built
    from ``params`` (default: its default parameters), for Scenario.check_fits."""
    from irw_gym.physics.vehicles import DEFAULT_VEHICLE, resolve_vehicle

    name, p = resolve_vehicle(vehicle or DEFAULT_VEHICLE, params)
    return _train_length(p, name)


def ranged_float(lo: float, hi: float, unit: str = ""):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(v) or not (lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"{v:g} is outside the allowed range [{lo:g}, {hi:g}]{(' ' + unit) if unit else ''}")
        return v

    return parse


def ranged_int(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not (lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"{v} is outside the allowed range [{lo}, {hi}]")
        return v

    return parse


def coupling_arg(text: str):
    from irw_gym.physics.theory import COUPLING_PRESETS

    if text in COUPLING_PRESETS:
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not one of {list(COUPLING_PRESETS)} nor a stiffness in N m/rad"
        ) from None
    if not math.isfinite(v) or v < 0.0 or v > 1e9:
        raise argparse.ArgumentTypeError(f"explicit k_psi {v:g} is outside the allowed range [0, 1e9] N m/rad")
    return v
