#!/usr/bin/env python
"""What a setpoint move does where a setpoint residual's gate opens: constant setpoints under a
training config's gate, on chosen scenarios.

A setpoint residual (``residual_setpoint_rad`` over ``feedback``, docs/control.md section 11)
acts only where its gate (``residual_flange_lock`` and friends, agents.controllers.ResidualGate)
is open. This runs, per scenario, the policy that always answers the same action a, i.e. a
setpoint of radial + residual_setpoint_rad x a x sign(curvature) wherever the gate of
``--config`` opens, through the evaluator's own path (agents.controllers.LearnedPolicy with the
config's gate, hold and setpoint; only the model is a constant), for each setpoint of
``--setpoints-mrad`` (0: ``feedback`` itself) beside ``coupled_eq7``. Printed per run: total
IRW wear [N], flange-contact share and the share of env steps with each pair's gate open.
Whether any setpoint move pays on a scenario, or every one loses whatever its sign and size,
is a property of the scenario and the gate, not of a trained policy::

    python scripts/setpoint_kick.py --suite results/heldout/envelope_s31.yaml --scenarios env01 \\
        --config configs/train/ppo_torque_setpoint_lock.yaml --setpoints-mrad=-20,-5,-2,0,2,5,20

With ``--policies`` the policy files given are run instead, each under its own gate (as
irw-eval runs them). Where the gate has the attack-angle test, the table also gives per pair
the median, over the steps with the gate open, of the lock's attack-angle mean (what
``residual_flange_lock_alpha_max_mrad`` bounds)::

    python scripts/setpoint_kick.py --suite envelope --policies results/alpha/alpha_torque_s0.zip
"""
from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np


class _Constant:
    """An SB3-like model that always answers ``value`` on every coupling."""

    def __init__(self, observation_space, n: int, value: float):
        self.observation_space, self.n, self.value = observation_space, n, value

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(np.shape(obs)[:-1] + (self.n,), self.value, np.float32), state


class _GateLog:
    """A ResidualGate that records its value at every env step, and where it has a flange lock
    whether the lock is BLOCKED (shut for the rest of the curve) and, with the attack-angle test,
    the lock's attack-angle mean of each locked pair [rad]."""

    def __init__(self, gate):
        self.gate, self.log, self.blocked, self.alpha = gate, [], [], []

    def reset(self, env, base=None):
        self.gate.reset(env, base)

    def __call__(self, env, observation):
        from agents.feedback import BLOCKED, LOCKED

        g = self.gate(env, observation)
        n = env.layout.n_couplings
        self.log.append(np.broadcast_to(np.asarray(g, dtype=float), (n,)).copy())
        lock = self.gate._lock
        self.blocked.append(np.zeros(n) if lock is None else (lock.state == BLOCKED).astype(float))
        if lock is not None and self.gate.flange_lock_alpha_rad is not None:
            self.alpha.append(np.where(lock.state == LOCKED, lock.alpha_mean, np.nan))
        return g

    def describe(self):
        return self.gate.describe()


def _run(job):
    import gymnasium as gym

    import irw_gym  # noqa: F401
    from agents.controllers import LearnedPolicy
    from agents.evaluate import evaluate_one
    from agents.registry import make_controller

    scenario, vehicle, config, run = job  # run: None (coupled_eq7), a setpoint [mrad] or a policy file
    if run is None:
        return evaluate_one(scenario, "coupled_eq7", record=False, vehicle=vehicle), None
    if isinstance(run, str):
        policy = make_controller(run)
    else:
        base = make_controller(config["residual_base"])
        probe = gym.make("irw_gym/CoupledBogie-v0", **base.env_kwargs)
        model = _Constant(probe.observation_space, probe.unwrapped.layout.n_couplings,
                          run * 1e-3 / config["residual_setpoint_rad"])
        probe.close()
        policy = LearnedPolicy(model, config=config, base=base, name=f"setpoint_{run:+g}mrad")
    policy.gate = _GateLog(policy.gate)
    r = evaluate_one(scenario, policy, record=False, vehicle=vehicle)
    log = policy.gate
    n = len(r["actuators"])
    if not log.log:
        return r, (np.zeros(n), np.zeros(n), np.full(n, np.nan))
    alpha = np.full(n, np.nan)
    if log.alpha:
        a = np.array(log.alpha)
        alpha = np.array([np.nanmedian(c) if np.isfinite(c).any() else np.nan for c in a.T])
    return r, (np.mean(log.log, axis=0), np.mean(log.blocked, axis=0), alpha)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="envelope", help="suite name or YAML file (default: envelope)")
    ap.add_argument("--scenarios", help="comma-separated scenario names of the suite (default: all of them)")
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--config", help="a training config with residual_setpoint_rad (its gate, hold and setpoint "
                                       "authority are used)")
    what.add_argument("--policies", help="comma-separated policy files of setpoint residuals, run as they are "
                                         "instead of constant setpoints")
    ap.add_argument("--setpoints-mrad", default="-20,-2,0,2,20",
                    help="with --config: setpoints over radial [mrad], comma-separated, each within "
                         "+-residual_setpoint_rad")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from agents.evaluate import UsageError, load_suite
    from agents.train import ConfigError, load_config

    if args.policies:
        from agents.registry import make_controller

        runs = args.policies.split(",")
        for f in runs:
            try:
                policy = make_controller(f)
            except (ValueError, OSError) as exc:
                ap.error(f"--policies {f}: {exc}")
            if not getattr(policy, "setpoint_rad", None):
                ap.error(f"--policies {f}: not a setpoint residual (its config has no residual_setpoint_rad)")
        config = None
    else:
        try:
            config = load_config(args.config)
        except (ConfigError, OSError) as exc:
            ap.error(f"--config: {exc}")
        sp = config.get("residual_setpoint_rad")
        if not sp or not config.get("residual_base"):
            ap.error(f"--config {args.config}: needs residual_base and residual_setpoint_rad (a setpoint residual)")
        try:
            runs = [float(x) for x in args.setpoints_mrad.split(",")]
        except ValueError:
            ap.error(f"--setpoints-mrad must be comma-separated numbers, got {args.setpoints_mrad!r}")
        if not runs or any(not np.isfinite(x) or abs(x) > sp * 1e3 for x in runs):
            ap.error(f"--setpoints-mrad: each must be within +-{sp * 1e3:g} mrad (the config's "
                     f"residual_setpoint_rad), got {args.setpoints_mrad!r}")
    if not (1 <= args.workers <= 64):
        ap.error(f"--workers must be in [1, 64], got {args.workers}")
    try:
        suite = load_suite(args.suite)
    except UsageError as exc:
        ap.error(str(exc))
    by_name = {s.name: s for s in suite["scenarios"]}
    names = args.scenarios.split(",") if args.scenarios else list(by_name)
    unknown = [n for n in names if n not in by_name]
    if unknown:
        ap.error(f"--scenarios: {unknown} not in {suite['path']} (it has {sorted(by_name)})")
    jobs = [(by_name[n], suite["vehicles"].get(n), config, r) for n in names for r in [None, *runs]]
    gate = "each policy's own" if config is None else \
        {k: v for k, v in config.items() if k.startswith("residual_flange") or k == "residual_curves_only"}
    print(f"{len(names)} scenarios x {len(runs) + 1} runs on {args.workers} workers; gate: {gate}", flush=True)

    def label(r):
        if r is None:
            return "coupled_eq7"
        if isinstance(r, str):
            return os.path.basename(r)
        return f"setpoint {r:+g} mrad" + (f" ({config['residual_base']})" if r == 0 else "")

    out = []
    with ProcessPoolExecutor(args.workers) as pool:
        for (sc, _, _, r), res in zip(jobs, pool.map(_run, jobs)):  # in order, as they finish
            out.append(res)
            print(f"  {len(out)}/{len(jobs)} runs ({sc.name}, {label(r)})", flush=True)
    print("\n| scenario | controller | wear [N] | flange share | gate open, share of steps per pair | "
          "lock BLOCKED, share of steps per pair | attack-angle mean while locked, median per pair [mrad] |")
    print("|---|---|---|---|---|---|---|")
    for (sc, _, _, r), (res, g) in zip(jobs, out):
        t = res["totals"]
        cells = ["", "", ""] if g is None else [" / ".join(f"{x:.3f}" for x in v) for v in g[:2]] + \
            [" / ".join("–" if not np.isfinite(x) else f"{x * 1e3:.1f}" for x in g[2])]
        print(f"| {sc.name} | {label(r)} | {t['wear_number_total_N']:.1f} | {t['flange_contact_share']:.3f} | "
              + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
