"""Validation during training: the learning curves' envelope score.

:class:`ValidationCallback` (an SB3 callback, used by ``irw-train`` when the config has a
``validation`` section) evaluates the policy being trained, as the evaluator would run it
(deterministic, its residual base, the current VecNormalize statistics), on a fixed set of
validation scenarios every ``every_steps`` timesteps and appends one JSON line per
evaluation to ``<run>/validation.jsonl``: timesteps, the mean training episode reward over
the last episodes, and per validation scenario the evaluator's totals (composite score,
IRW wear, flange share, max Y/Q). ``scripts/learning_curves.py`` plots them over seeds.

The validation scenarios are a small Latin-hypercube design over the operating envelope with
their own design seed (:data:`VALIDATION_DESIGN_SEED`) and training-range irregularity seeds:
neither the envelope suite (the test set) nor a training episode.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

VALIDATION_DESIGN_SEED = 7
DEFAULT_SCENARIOS = 8


def validation_scenarios(n: int = DEFAULT_SCENARIOS) -> list:
    from irw_gym.envs.envelope import TRAINING_SEEDS, default_envelope

    return default_envelope().design(n, VALIDATION_DESIGN_SEED, corners=False, seeds=TRAINING_SEEDS, prefix="val")


def evaluate_policy(model, config: Mapping, vec_normalize, scenarios) -> list[dict[str, Any]]:
    """The evaluator's totals of the policy (model + statistics + config) on ``scenarios``."""
    from agents import sb3io
    from agents.controllers import LearnedPolicy
    from agents.evaluate import evaluate_one
    from agents.registry import make_controller

    stats = sb3io._prepared(sb3io.normalization_of(vec_normalize)) if vec_normalize is not None else None
    base = make_controller(config["residual_base"]) if config.get("residual_base") else None
    out = []
    for sc in scenarios:
        policy = LearnedPolicy(model, stats, config, name="validation", base=base)
        t = evaluate_one(sc, policy, record=False)["totals"]
        out.append({"scenario": sc.name, **{k: t[k] for k in ("score", "wear_number_total_N", "flange_contact_share",
                                                                   "max_Y_over_Q", "derailed")}})
    return out


def _callback_class():
    from stable_baselines3.common.callbacks import BaseCallback

    class ValidationCallback(BaseCallback):
        """Every ``every_steps`` timesteps: the policy's totals on the validation scenarios."""

        def __init__(self, every_steps: int, path: Path, config: Mapping, vec_normalize=None,
                     n_scenarios: int = DEFAULT_SCENARIOS):
            super().__init__()
            self.every = int(every_steps)
            self.path = Path(path)
            self.config = dict(config)
            self.vec_normalize = vec_normalize
            self.scenarios = validation_scenarios(n_scenarios)
            self._next = self.every

        def _evaluate(self) -> None:
            t0 = time.perf_counter()
            rows = evaluate_policy(self.model, self.config, self.vec_normalize, self.scenarios)
            rewards = [ep["r"] for ep in self.model.ep_info_buffer] if self.model.ep_info_buffer else []
            doc = {"timesteps": int(self.num_timesteps),
                   "train_episode_reward_mean": float(np.mean(rewards)) if rewards else None,
                   "score_mean": float(np.mean([r["score"] for r in rows])),
                   "wear_total_N": float(np.sum([r["wear_number_total_N"] for r in rows])),
                   "wall_s": round(time.perf_counter() - t0, 1), "scenarios": rows}
            with self.path.open("a") as fh:
                fh.write(json.dumps(doc, allow_nan=False) + "\n")
            if self.logger is not None:
                self.logger.record("validation/score_mean", doc["score_mean"])
                self.logger.record("validation/wear_total_N", doc["wear_total_N"])

        def _on_training_start(self) -> None:
            if self.num_timesteps == 0:
                self._evaluate()  # the untrained policy (near-zero residual): the curve's starting point
            self._next = (self.num_timesteps // self.every + 1) * self.every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self._next:
                self._evaluate()
                self._next += self.every
            return True

        def _on_training_end(self) -> None:
            if self.num_timesteps > self._next - self.every:
                self._evaluate()

    return ValidationCallback


def ValidationCallback(*args, **kwargs):  # noqa: N802 - a class factory (SB3 imported lazily)
    return _callback_class()(*args, **kwargs)
