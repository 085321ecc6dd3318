"""The controller registry: one table of names that ``irw-eval``, ``irw-train`` and the docs read.

Each entry (:class:`ControllerSpec`) is a name, a factory (no arguments -> a
:class:`~agents.controllers.Controller`), a one-line description, the env kwargs the
controller needs (``gymnasium.make`` arguments: ``action_mode``, ``coupling``, ...), its kind
and whether it may serve as ``irw-train``'s ``residual_base``:

* ``irw-eval --controllers a,b`` and :func:`make_controller` resolve names here (besides an
  explicit ``k_psi=<N m/rad>`` and a path to a policy zip);
* ``irw-train`` accepts as ``residual_base`` the names of :func:`residual_base_names`;
* the README's controller table is :func:`markdown_table` (a test keeps the two equal).

A new controller is one :func:`register_controller` call::

    class Constant(Controller):
        name = "constant"
        def _act(self, obs, deterministic):
            return np.full(self.n_couplings, 0.1)

    register_controller("constant", Constant, "a constant 1.5 kN m on every coupling")

A controller registered at run time is known in this process: ``irw-eval --workers 1`` (the
worker processes of ``--workers`` > 1 import the registry afresh; register it in a module
they import, e.g. beside the built-in entries below, to use it there).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from agents import sb3io
from agents.controllers import ClassicalController, Controller, LearnedPolicy, PassiveController, policy_env_kwargs
from irw_gym.envs.config import COUPLINGS

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
KINDS = ("passive", "classical", "feedback", "oracle", "learned", "custom")


@dataclass(frozen=True)
class ControllerSpec:
    """One registry entry. ``kwargs``: the env kwargs it needs, as a mapping (given to the
    controller :meth:`make` builds), a callable returning one (read without building it, e.g.
    from a policy file), or None (then the controller is asked:
    :attr:`~agents.controllers.Controller.env_kwargs`); read them with :meth:`env_kwargs`."""

    name: str
    factory: Callable[[], Controller]
    description: str
    kwargs: Mapping[str, Any] | Callable[[], Mapping[str, Any]] | None = None
    kind: str = "custom"
    residual_base: bool = False

    def env_kwargs(self) -> dict[str, Any]:
        """The env kwargs the controller needs (without scenario and vehicle)."""
        e = self.kwargs
        if e is None:
            return dict(self.factory().env_kwargs)
        return dict(e() if callable(e) else e)

    def make(self) -> Controller:
        """The factory's controller, with the env kwargs of the entry if it names them."""
        ctrl = self.factory()
        if not isinstance(ctrl, Controller):
            raise TypeError(f"controller {self.name!r}: the factory must return a Controller, got {type(ctrl).__name__}")
        if isinstance(self.kwargs, Mapping) and ctrl.env_kwargs != dict(self.kwargs):
            try:
                ctrl.env_kwargs = dict(self.kwargs)
            except AttributeError:  # a class that states its own env kwargs
                raise ValueError(f"controller {self.name!r} is registered with env kwargs {dict(self.kwargs)} but "
                                 f"states {ctrl.env_kwargs}") from None
        return ctrl


_REGISTRY: dict[str, ControllerSpec] = {}


def register_controller(name: str, factory: Callable[[], Controller], description: str,
                        env_kwargs: Mapping[str, Any] | Callable[[], Mapping[str, Any]] | None = None, *,
                        kind: str = "custom", residual_base: bool = False) -> ControllerSpec:
    """Add (or replace) the controller ``name``; returns its entry."""
    if not isinstance(name, str) or not name or "," in name or "/" in name or name.endswith(".zip") \
            or name.startswith("k_psi="):
        raise ValueError(f"controller name must be a non-empty word (no ',', '/', '.zip', 'k_psi='), got {name!r}")
    if not callable(factory):
        raise ValueError(f"controller {name!r}: factory must be callable, got {factory!r}")
    if kind not in KINDS:
        raise ValueError(f"controller {name!r}: kind must be one of {list(KINDS)}, got {kind!r}")
    spec = ControllerSpec(name, factory, str(description), env_kwargs, kind, bool(residual_base))
    _REGISTRY[name] = spec
    return spec


def unregister_controller(name: str) -> None:
    """Remove a controller registered at run time (the built-in ones come back as they were)."""
    _REGISTRY.pop(name, None)
    if name in _BUILTIN:
        _REGISTRY[name] = _BUILTIN[name]


def controller_names() -> list[str]:
    """The registered names, in registration order."""
    return list(_REGISTRY)


def controller_spec(name: str) -> ControllerSpec:
    if name not in _REGISTRY:
        raise ValueError(f"unknown controller {name!r}: give one of {controller_names()}")
    return _REGISTRY[name]


def residual_base_names() -> list[str]:
    """The controllers ``irw-train`` accepts as ``residual_base``."""
    return [n for n, s in _REGISTRY.items() if s.residual_base]


# ------------------------------------------------------------------------------ building --
def load_policy(path: str | Path, name: str | None = None) -> LearnedPolicy:
    """Load a policy file (:mod:`agents.sb3io`: an SB3 zip carrying its training config and
    VecNormalize statistics, or the older layout with them beside it; an older config's
    ``passive_spring`` is read as ``coupling``). Its ``residual_base`` is built from this
    registry. Raises :class:`~agents.sb3io.PolicyLoadError` naming the file if it is missing,
    not an SB3 zip, corrupted, incomplete (a needed part found neither inside nor beside it)
    or inconsistent."""
    pf = sb3io.read_policy_file(path)
    rb = pf.config.get("residual_base")
    if rb is not None and rb not in residual_base_names():
        raise sb3io.PolicyLoadError(f"policy file {pf.path}: its residual_base {rb!r} is not a registered residual "
                                    f"base ({residual_base_names()})")
    model = sb3io.load_model(pf)
    return LearnedPolicy(model, sb3io.prepared_normalization(pf), pf.config, name=name or pf.path.stem,
                         path=str(pf.path), sources=pf.sources, base=make_controller(rb) if rb else None)


def make_controller(spec: str | float | Controller) -> Controller:
    """A controller from a registered name (:func:`controller_names`), an explicit k_psi
    [N m/rad] (``k_psi=433500`` or a number: a passive controller) or a path to a policy zip."""
    if isinstance(spec, Controller):
        return spec
    s = str(spec)
    if s in _REGISTRY:
        return _REGISTRY[s].make()
    num = s[len("k_psi="):] if s.startswith("k_psi=") else s
    try:
        k_psi = float(num)
    except ValueError:
        pass
    else:
        return PassiveController(k_psi)  # ValueError naming the allowed range
    if s.endswith(".zip") or "/" in s or Path(s).exists():
        return load_policy(s)
    raise ValueError(f"unknown controller {s!r}: give one of {controller_names()}, k_psi=<N m/rad>, "
                     "or a path to a policy .zip")


def markdown_table() -> str:
    """The registry as a markdown table (name, kind, env kwargs, description): the README's."""
    def fmt(kw: Mapping) -> str:
        return ", ".join(f"`{k}={v!r}`".replace("'", '"') for k, v in kw.items())

    rows = ["| name | kind | env kwargs | description |", "| --- | --- | --- | --- |"]
    for s in _REGISTRY.values():
        rows.append(f"| `{s.name}` | {s.kind} | {fmt(s.env_kwargs())} | {s.description} |")
    return "\n".join(rows)


# ------------------------------------------------------------------------------ built-in --
def _feedback():
    from agents import feedback

    return feedback


def _passive_best():
    from agents import passive_best

    return passive_best


def _learned(name: str):
    path = PRETRAINED_DIR / f"{name}.zip"
    return (lambda: load_policy(path, name=name)), (lambda: policy_env_kwargs(sb3io.read_policy_file(path).config))


_DESCRIPTIONS = {
    "single_axle": "two independent single-axle bogies (k_psi = 0), actuator at zero",
    "two_axle": "the rigid yaw lock of a two-axle bogie (100 x eq. 7), actuator at zero",
    "coupled_eq7": "the paper's passive coupled bogie, k_psi of eq. (7), actuator at zero (the reference)",
}
for _name in COUPLINGS:  # one passive controller per passive coupling of the env
    register_controller(_name, lambda n=_name: PassiveController(n), _DESCRIPTIONS[_name], kind="passive")
register_controller("classical", ClassicalController,
                    "cant-deficiency stiffness schedule emulated by the torque actuator on the eq.-(7) spring "
                    "(sensors + track database)", kind="classical", residual_base=True)
register_controller("classical_stiffness",
                    lambda: ClassicalController(action_mode="stiffness", coupling="single_axle",
                                                name="classical_stiffness"),
                    "the same schedule commanded as the coupling stiffness, no passive spring (semi-active)",
                    kind="classical", residual_base=True)
register_controller("feedback", lambda: _feedback().FeedbackController("torque"),
                    "sensor-only feedback: PI on each pair's radial error (measured relative yaw - 2 b kappa) over "
                    "the eq.-(7) spring, on curves (docs/control.md)",
                    kind="feedback", residual_base=True)
register_controller("feedback_stiffness", lambda: _feedback().FeedbackController("stiffness"),
                    "the same law commanded as the coupling stiffness, no passive spring (semi-active)",
                    kind="feedback", residual_base=True)
for _name, _mode, _what in (
        ("feedback_flange_passive", "torque", "`feedback` that leaves a pair to the eq.-(7) spring alone while both "
                                              "its wheelsets run at one flange (FlangeLock factor 1: PI off; "
                                              "docs/control.md section 8)"),
        ("feedback_stiffness_flange_passive", "stiffness", "`feedback_stiffness` that commands the eq.-(7) stiffness "
                                                           "while both wheelsets of a pair run at one flange")):
    register_controller(_name, lambda n=_name, m=_mode: _feedback().FeedbackController(
        m, lock=_feedback().FlangeLock(factor=1.0), name=n), _what, kind="feedback", residual_base=True)
register_controller("passive_best", lambda: _passive_best().PassiveBest(),
                    "the best constant k_psi of each scenario, searched with hindsight on its plant "
                    "(a reference for every passive design, not deployable)", kind="oracle")
for _name, _what in (("learned_torque", "shipped PPO setpoint residual on `feedback` (moves a pair's radial setpoint by up to "
                                        "+-20 mrad, on curves, only while the pair is latched at one flange with its attack "
                                        "angle in 6-12 mrad), torque mode, trained on the envelope: the median of 3 seeds "
                                        "(agents/pretrained/README.md)"),
                     ("learned_stiffness", "shipped PPO setpoint residual on `feedback_stiffness` (the same gate and "
                                           "+-20 mrad setpoints, held by the commanded stiffness), stiffness mode, "
                                           "trained on the envelope: the median of 3 seeds")):
    _factory, _kwargs = _learned(_name)
    register_controller(_name, _factory, _what, _kwargs, kind="learned")
_BUILTIN = dict(_REGISTRY)
LEARNED_NAMES = tuple(n for n, s in _BUILTIN.items() if s.kind == "learned")
