"""``passive_best``: the best constant coupling stiffness per scenario, found with hindsight.

A reference for every passive design, not a deployable controller: for each scenario it
searches the constant k_psi that minimises the evaluator's composite score
(:func:`agents.evaluate.composite_score`: wear, flange contact, Y/Q, restoring on tangent
track, derailment) *on that scenario's plant*, knowing the scenario and its plant deviations
in advance (it reads ``env.unwrapped.episode.scenario``, which no deployable controller may).

Search (:func:`search_best_k`): the score at the factors :data:`GRID` of the nominal eq.-(7)
stiffness k7 (0 ... 3 k7, denser around k7, where a k_sx deviation of the plant moves the
optimum), then golden-section refinement of k over the bracket around the best grid point
(:data:`REFINE_STEPS` evaluations). The optimum can be razor sharp: on the R 200 m / 20 mm /
40 km/h curve with k_sx 20 % below nominal only 0.80 k7 keeps the IRW wheelsets off their
flanges (34 N), 0.75 k7 and 0.85 k7 give 1900 N (docs/control.md); a grid alone misses it.

The search costs ``len(GRID) + REFINE_STEPS`` episodes per scenario. Results are kept in a
table (``configs/passive_best.yaml``: scenario fingerprint -> k_psi, written by
``python scripts/passive_best.py --suite NAME``); the controller uses the table where it
holds the scenario and searches otherwise.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from agents.controllers import Controller

GRID = (0.0, 0.5, 0.7, 0.8, 0.9, 1.0, 1.15, 1.5, 3.0)  # x k_psi(eq. 7)
REFINE_STEPS = 4
TABLE_FILE = Path(__file__).resolve().parents[1] / "irw_gym" / "configs" / "passive_best.yaml"
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def fingerprint(scenario, vehicle: str | None = None) -> str:
    """A short stable key of a scenario as run (all its fields, name excluded) and the vehicle."""
    d = {k: v for k, v in scenario.to_dict().items() if k != "name"}
    text = json.dumps({"scenario": d, "vehicle": vehicle or "three_car"}, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def search_best_k(score: Callable[[float], float], k7: float, grid=GRID, refine_steps: int = REFINE_STEPS,
                  ) -> tuple[float, float, list[tuple[float, float]]]:
    """Minimise ``score(k_psi)`` over constant stiffnesses [N m/rad]: ``grid`` (factors of
    ``k7``) then golden-section refinement in the bracket around the best grid point. Returns
    (best k, its score, every (k, score) evaluated, in order). Ties keep the k closest to k7."""
    seen: list[tuple[float, float]] = []
    cache: dict[float, float] = {}

    def f(k: float) -> float:
        k = float(k)
        if k not in cache:
            cache[k] = float(score(k))
            seen.append((k, cache[k]))
        return cache[k]

    ks = sorted({float(g) * k7 for g in grid})
    vals = [f(k) for k in ks]
    best = min(range(len(ks)), key=lambda i: (vals[i], abs(ks[i] - k7)))
    lo, hi = ks[max(best - 1, 0)], ks[min(best + 1, len(ks) - 1)]
    a, b = lo, hi  # golden-section search on [a, b]: one new evaluation per step
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(max(refine_steps - 2, 0)):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    k_best, s_best = min(seen, key=lambda ks_: (ks_[1], abs(ks_[0] - k7)))
    return k_best, s_best, seen


def episode_score(scenario, k_psi: float, vehicle: str | None = None, seed: int = 0) -> float:
    """The composite score of the passive coupling ``k_psi`` [N m/rad] on ``scenario``."""
    from agents.controllers import PassiveController
    from agents.evaluate import evaluate_one

    return evaluate_one(scenario, PassiveController(float(k_psi)), seed=seed, record=False,
                        vehicle=vehicle)["totals"]["score"]


def load_table(path: str | Path = TABLE_FILE) -> dict[str, float]:
    """The stored search results (fingerprint -> k_psi [N m/rad]); empty if there is no file."""
    import yaml

    p = Path(path)
    if not p.is_file():
        return {}
    data = yaml.safe_load(p.read_text()) or {}
    rows = data.get("results", {}) if isinstance(data, Mapping) else {}
    return {str(k): float(v["k_psi_N_m_per_rad"]) for k, v in rows.items()}


class PassiveBest(Controller):
    """The best constant k_psi of each scenario with hindsight (see the module docstring).

    Runs the env in torque mode with the actuator at zero; in ``bind`` (after each reset) it
    takes the scenario as run from the env, finds its k_psi (stored table or search) and sets
    the mechanism spring to it before the first step (the train starts at rest in the straight:
    the spring holds no deflection yet, so this is the same as building the env with it).
    ``grid`` and ``refine_steps`` are the search's (:func:`search_best_k`; :data:`GRID`,
    :data:`REFINE_STEPS` by default, as the stored table was made).
    """

    needs_binding = True
    name = "passive_best"

    def __init__(self, table: Mapping[str, float] | None = None, search: bool = True, grid=GRID,
                 refine_steps: int = REFINE_STEPS):
        super().__init__()
        self.table = dict(load_table() if table is None else table)
        self.search = bool(search)
        self.grid, self.refine_steps = tuple(grid), int(refine_steps)  # see search_best_k
        self.k_psi: float | None = None
        self.source = ""
        self.searched: list[tuple[float, float]] = []

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return {"action_mode": "torque", "coupling": "coupled_eq7", "observation_mode": "sensors"}

    def bind(self, env) -> None:
        super().bind(env)
        u = env.unwrapped
        if u.action_mode != "torque":
            raise ValueError(f"{self.name}: needs action_mode='torque' (action 0 = no actuator torque)")
        sc = u.episode.scenario  # hindsight: the scenario and its plant, known in advance
        key = fingerprint(sc, u.vehicle)
        if key in self.table:
            self.k_psi, self.source = self.table[key], "table"
        elif self.search:
            k7 = u.layout.couplings[0].k_psi_eq7_N_m_per_rad
            self.k_psi, _, self.searched = search_best_k(lambda k: episode_score(sc, k, u.vehicle), k7, self.grid,
                                                         self.refine_steps)
            self.table[key] = self.k_psi
            self.source = "search"
        else:
            raise ValueError(f"{self.name}: scenario {sc.name!r} is not in the stored table and search is off")
        u.sim.set_coupling_stiffness(self.k_psi)

    def _act(self, obs, deterministic):
        return np.zeros(self.n_couplings)

    def describe(self):
        return {**super().describe(), "k_psi_N_m_per_rad": self.k_psi, "source": self.source,
                "evaluated": [list(x) for x in self.searched]}
