#!/usr/bin/env python
"""Can a stiffness schedule over what a controller knows (speed x cant deficiency) pick the
coupling stiffness that the hindsight search picks? Fitted to the constant-coupling runs of
``scripts/schedule_data.py`` (curves of the training envelope) and judged leave-one-out.

At every node (V_n, d_n) of the grid the factor f of ``FACTORS`` is chosen that minimises the
kernel-weighted mean over the training curves i of

    L_i(f) = W_i(f) / (W_i(1) + W0) + LOSS_WEIGHT * max(0, W_i(f) - 1.05 W_i(1) - 20 N) / (W_i(1) + W0)

(W_i(f): total IRW wear of curve i with k_psi = f x eq. 7; W_i(1): eq. 7; W0 = 50 N keeps
near-zero-wear curves from dominating), i.e. the relative wear with a penalty for losing to
eq. 7 by more than the issue's 5 % + 20 N; weights exp(-r^2 / 2) over the scaled distance r
of a curve's (V, d) to the node (scales ``--sigma-speed``, ``--sigma-deficiency``). Where the
weights are thin (sum < ``MIN_WEIGHT``) or no factor beats eq. 7 by ``MARGIN`` the node keeps
eq. 7 (f = 1). Printed: the table, and the in-sample and leave-one-out estimates of total wear
and of the curves lost to eq. 7 (the schedule fitted without curve i, read bilinearly at curve
i; the wear at a factor between two of the runs is interpolated linearly), for the default
loss and for plain total wear (no penalty, no margin).

With ``--setpoints`` the choices are instead the `feedback` setpoints of the data's
``setpoint_runs`` (``schedule_data.py --setpoints-mrad``; docs/control.md section 5, the setpoints
of section 6): the same loss L_i (still against eq. 7), minimised by kernel weighting over
(V, d, ln R) directly at each curve's own features (setpoints are discrete: nothing to
interpolate); radial (0) unless a setpoint beats it by ``MARGIN`` (and, as above, also fitted
to plain total wear with no margin).
Printed: each constant setpoint, the best per curve with hindsight, an oracle that holds a setpoint
wherever radial's own wear says the pair runs at a flange (``ORACLE_WEAR_N``), and the rules in
sample and leave one out.

    python scripts/fit_schedule.py docs/data/schedule_curves.jsonl   # the shipped runs, or a new data file
    python scripts/fit_schedule.py docs/data/schedule_curves.jsonl --setpoints
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from agents.evaluate import wear_allowance_N

SPEED_KMH = (5.0, 10.0, 20.0, 35.0, 50.0, 70.0)  # grid nodes, speed [km/h]
DEFICIENCY = (-1.0, -0.6, -0.3, -0.1, 0.1, 0.3, 0.6, 1.0)  # grid nodes, cant deficiency [m/s^2]
W0_N = 50.0
LOSS_WEIGHT = 2.0
MIN_WEIGHT = 1.0
MARGIN = 0.05
ORACLE_WEAR_N = (300.0, 3000.0)  # --setpoints: radial's wear above which the oracle rows hold the setpoint [N]


def load(path):
    """The curves of a ``schedule_data.py`` file: rows, factors, (V [m/s], d [m/s^2]), wear [N]."""
    try:
        with open(path) as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
    except (OSError, ValueError) as exc:
        raise SystemExit(f"fit_schedule: error: {path}: {exc}") from None
    if not rows:
        raise SystemExit(f"{path}: no curves")
    f = np.array(rows[0]["factors"], dtype=float)
    if 1.0 not in f:
        raise SystemExit(f"{path}: the factors must include 1 (eq. 7)")
    x = np.array([[r["speed_m_s"], r["cant_deficiency_m_s2"]] for r in rows])
    w = np.array([[run["wear_number_total_N"] for run in r["runs"]] for r in rows])
    return rows, f, x, w


def excess(w, w7):
    """Wear [N] beyond the loss rule's allowance against eq. 7's ``w7`` [N]
    (the benchmark's wear rule, 5 % + 20 N): > 0 is a loss."""
    return w - wear_allowance_N(w7)


def n_lost(y, w7) -> int:
    """How many curves of wear ``y`` [N] lose to eq. 7's ``w7`` [N] by the rule of :func:`excess`."""
    return int(np.sum(excess(y, w7) > 0.0))


def penalised(w, w7):
    """L_i of every curve (rows of ``w``, wear [N] per choice) against its eq.-7 wear ``w7`` [N]
    (curves x 1): relative wear with the penalty for losing (module docstring)."""
    return (w + LOSS_WEIGHT * np.maximum(0.0, excess(w, w7))) / (w7 + W0_N)


def losses(f, w):
    """L_i(f) of every curve and factor (see the module docstring)."""
    return penalised(w, w[:, list(f).index(1.0)][:, None])


def choose(q, x, L, sigma, j0, margin=MARGIN):
    """For each query point of ``q`` (points x features) the choice (column of ``L``, curves x
    choices) of least kernel-weighted mean loss over the curves at ``x`` (curves x features),
    scales ``sigma`` per feature; ``j0`` where the weights are thin or nothing beats it by ``margin``."""
    out = np.full(len(q), j0)
    for n, p in enumerate(q):
        om = np.exp(-0.5 * np.sum(((x - p) / np.asarray(sigma)) ** 2, axis=1))
        if om.sum() < MIN_WEIGHT:
            continue
        mean = om @ L / om.sum()
        j = int(np.argmin(mean))
        if mean[j] < (1.0 - margin) * mean[j0]:
            out[n] = j
    return out


def choose_loo(x, L, sigma, j0, margin=MARGIN):
    """:func:`choose` at each curve of ``x`` from all the other curves (leave one out)."""
    return np.array([choose(x[i:i + 1], np.delete(x, i, 0), np.delete(L, i, 0), sigma, j0, margin)[0]
                     for i in range(len(x))])


def fit(f, x, L, sigma, margin=MARGIN):
    """The schedule table (speed nodes [m/s], deficiency nodes [m/s^2], factor per node) for the
    losses ``L`` (curves x factors) and kernel scales ``sigma`` = (speed [m/s], d [m/s^2])."""
    vn = np.array(SPEED_KMH) / 3.6
    dn = np.array(DEFICIENCY)
    nodes = np.array([(v, d) for v in vn for d in dn])
    table = np.asarray(f)[choose(nodes, x, L, sigma, list(f).index(1.0), margin)].reshape(len(vn), len(dn))
    return vn, dn, table


def read(vn, dn, table, x):
    """The schedule's factor at each (V, d) of ``x``: bilinear, held beyond the grid's edges."""
    return np.array([np.interp(v, vn, [np.interp(d, dn, row) for row in table]) for v, d in x])


def wear_at(f, w, fac):
    """Total wear of each curve at factor ``fac`` (linear between the factors run)."""
    return np.array([np.interp(q, f, wi) for q, wi in zip(fac, w)])


def study(f, x, w, L, sigma, margin=MARGIN) -> dict:
    """The fitted table and the in-sample / leave-one-out wear of every curve."""
    vn, dn, table = fit(f, x, L, sigma, margin)
    loo = np.empty(len(x))
    for i in range(len(x)):
        keep = np.arange(len(x)) != i
        loo[i] = wear_at(f, w[i:i + 1], read(*fit(f, x[keep], L[keep], sigma, margin), x[i:i + 1]))[0]
    return {"nodes": (vn, dn), "table": table, "in_sample": wear_at(f, w, read(vn, dn, table, x)), "loo": loo}


def setpoint_study(rows, w7, sigma) -> int:
    """The setpoint rule of ``--setpoints`` (module docstring), printed."""
    if any("setpoint_runs" not in r for r in rows) or len({tuple(r["setpoints_mrad"]) for r in rows}) != 1:
        raise SystemExit("fit_schedule: error: --setpoints needs every row with the same setpoints_mrad "
                         "(schedule_data.py --setpoints-mrad)")
    sp = np.array(rows[0]["setpoints_mrad"], dtype=float)
    if 0.0 not in sp or len(sp) < 2:
        raise SystemExit("fit_schedule: error: --setpoints needs the radial setpoint 0 and another one "
                         "among setpoints_mrad")
    j0 = list(sp).index(0.0)
    w = np.array([[run["wear_number_total_N"] for run in r["setpoint_runs"]] for r in rows])
    x = np.array([[r["speed_m_s"], r["cant_deficiency_m_s2"], np.log(r["radius_m"])] for r in rows])
    L = penalised(w, w7[:, None])

    def line(label, y):
        print(f"| {label} | {y.sum():.0f} | {y.sum() / w7.sum():.3f} | {n_lost(y, w7)} |")

    print(f"\n## feedback setpoints {[float(v) for v in sp]} mrad; kernel over (V, d, ln R), scales "
          f"{sigma[0] * 3.6:g} km/h, {sigma[1]:g} m/s^2, {sigma[2]:g}\n")
    print("| setpoint | total IRW wear [N] | x eq. 7 | lost to eq. 7 (> 5 % + 20 N) |\n|---|---|---|---|")
    for j, v in enumerate(sp):
        line(f"{v:+g} mrad on every curve" if v else "radial (feedback)", w[:, j])
    best = np.argmin(w, axis=1)
    line("best per curve (hindsight)", w[np.arange(len(w)), best])
    for thr in ORACLE_WEAR_N:  # an oracle of the flange state: radial's own wear on the curve
        for j, v in enumerate(sp):
            if v:
                line(f"{v:+g} mrad where radial wears >= {thr:g} N (oracle), radial elsewhere",
                     np.where(w[:, j0] >= thr, w[:, j], w[:, j0]))
    picks = {}
    for label, loss, margin in (("rule", L, MARGIN), ("rule on plain wear, no margin", w, 0.0)):
        line(f"{label}, in sample", w[np.arange(len(w)), choose(x, x, loss, sigma, j0, margin)])
        picks[label] = choose_loo(x, loss, sigma, j0, margin)
        line(f"{label}, leave one out", w[np.arange(len(w)), picks[label]])
    # whether, not which sign: radial or the better nonzero setpoint of each curve (its sign given with hindsight)
    other = w[:, sp != 0.0].min(axis=1)
    w2 = np.column_stack([w[:, j0], other])
    line("rule on plain wear, sign given with hindsight, leave one out",
         w2[np.arange(len(w)), choose_loo(x, w2, sigma, 0, 0.0)])
    print()
    for label, pick in (("best per curve (hindsight)", best), *((f"{k}, leave one out", v) for k, v in picks.items())):
        print(f"{label}: " + ", ".join(f"{v:+g} mrad on {int(np.sum(pick == j))}" for j, v in enumerate(sp)))
    nz = w[:, sp != 0.0]
    if nz.shape[1] == 2 and np.all(nz.std(axis=0) > 0):  # a correlation of two varying columns
        a, b = nz.T
        rel = np.median(np.abs(a - b) / np.maximum(w[:, j0], W0_N))
        print(f"the two nonzero setpoints: wear differs by a median {rel:.1%} of radial's, "
              f"correlation {np.corrcoef(a, b)[0, 1]:.3f}")
    win, lose, tread = other < 0.95 * w[:, j0] - 20.0, excess(other, w[:, j0]) > 0.0, w[:, j0] < ORACLE_WEAR_N[0]
    span = f"; radial's wear there {w[win, j0].min():.0f} ... {w[win, j0].max():.0f} N" if win.any() else ""
    print(f"the better nonzero setpoint beats radial by 5 % + 20 N on {int(win.sum())} curves "
          f"({np.sum(w[win, j0] - other[win]):.0f} N together{span}), loses by as much on {int(lose.sum())}, "
          f"{int(np.sum(lose & tread))} of them among the {int(tread.sum())} where radial wears "
          f"< {ORACLE_WEAR_N[0]:g} N")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data")
    ap.add_argument("--sigma-speed", type=float, default=8.0, help="kernel scale in speed [km/h]")
    ap.add_argument("--sigma-deficiency", type=float, default=0.15, help="kernel scale in cant deficiency [m/s^2]")
    ap.add_argument("--setpoints", action="store_true", help="fit a rule over the feedback setpoints instead")
    ap.add_argument("--sigma-log-radius", type=float, default=0.5, help="kernel scale in ln(radius) (--setpoints)")
    args = ap.parse_args(argv)
    if args.sigma_speed <= 0 or args.sigma_deficiency <= 0 or args.sigma_log_radius <= 0:
        ap.error("--sigma-speed, --sigma-deficiency and --sigma-log-radius must be > 0")
    rows, f, x, w = load(args.data)
    sigma = (args.sigma_speed / 3.6, args.sigma_deficiency)
    w7 = w[:, list(f).index(1.0)]
    if args.setpoints:
        return setpoint_study(rows, w7, (*sigma, args.sigma_log_radius))
    print(f"{len(rows)} curves of the training envelope; factors {[float(q) for q in f]} x eq. 7; "
          f"eq. 7 total {w7.sum():.0f} N; kernel scales {args.sigma_speed:g} km/h, {args.sigma_deficiency:g} m/s^2")
    print("each constant on every curve: " + ", ".join(
        f"f = {q:g} {w[:, j].sum() / w7.sum():.3f} x ({n_lost(w[:, j], w7)} lost)"
        for j, q in enumerate(f)))
    best = w.min(axis=1)
    print(f"best constant per curve (hindsight, knowing the plant): {best.sum() / w7.sum():.3f} x eq. 7")
    wins = best < 0.95 * w7
    by = {float(q): int(np.sum(wins & (np.argmin(w, axis=1) == j))) for j, q in enumerate(f)}
    print(f"curves where the best factor beats eq. 7 by > 5 %: {int(wins.sum())} of {len(rows)}; "
          f"best factor among them: {by}")
    if 0.0 in f:
        soft = w[:, list(f).index(0.0)] < 0.95 * w7
        gauge = np.array([r["scenario"].get("vehicle_overrides", {}).get("contact.gauge_m", 1.435) for r in rows])
        print("f = 0 beats eq. 7 by > 5 %, by the plant's (hidden) gauge: " + ", ".join(
            f"{g:.3f} m: {soft[gauge == g].mean():.0%} of {int(np.sum(gauge == g))}" for g in np.unique(gauge)))
    for label, L, margin in (("relative wear + loss penalty (default)", losses(f, w), MARGIN),
                             ("plain total wear, no margin", w, 0.0)):
        r = study(f, x, w, L, sigma, margin)
        vn, dn = r["nodes"]
        print(f"\n## Schedule fitted to {label}\n")
        print("| V [km/h] \\ d [m/s^2] | " + " | ".join(f"{d:g}" for d in dn) + " |")
        print("|---" * (len(dn) + 1) + "|")
        for a, v in enumerate(vn):
            print(f"| {v * 3.6:g} | " + " | ".join(f"{t:g}" for t in r["table"][a]) + " |")
        print(f"\nnodes off eq. 7: {int(np.sum(r['table'] != 1.0))} of {r['table'].size}")
        for name in ("in_sample", "loo"):
            y = r[name]
            lost = n_lost(y, w7)
            print(f"{name.replace('_', ' ').replace('loo', 'leave one out')}: total {y.sum():.0f} N = "
                  f"{y.sum() / w7.sum():.3f} x eq. 7; lost to eq. 7 (> 5 % + 20 N) on {lost} of {len(rows)} curves")
    return 0


if __name__ == "__main__":
    sys.exit(main())
