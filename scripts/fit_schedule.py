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

    python scripts/fit_schedule.py docs/data/schedule_curves.jsonl   # the shipped runs, or a new data file
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

SPEED_KMH = (5.0, 10.0, 20.0, 35.0, 50.0, 70.0)  # grid nodes, speed [km/h]
DEFICIENCY = (-1.0, -0.6, -0.3, -0.1, 0.1, 0.3, 0.6, 1.0)  # grid nodes, cant deficiency [m/s^2]
W0_N = 50.0
LOSS_WEIGHT = 2.0
MIN_WEIGHT = 1.0
MARGIN = 0.05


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


def losses(f, w):
    """L_i(f) of every curve and factor (see the module docstring)."""
    w7 = w[:, list(f).index(1.0)][:, None]
    return (w + LOSS_WEIGHT * np.maximum(0.0, w - 1.05 * w7 - 20.0)) / (w7 + W0_N)


def fit(f, x, L, sigma, margin=MARGIN):
    """The schedule table (speed nodes [m/s], deficiency nodes [m/s^2], factor per node) for the
    losses ``L`` (curves x factors) and kernel scales ``sigma`` = (speed [m/s], d [m/s^2])."""
    vn = np.array(SPEED_KMH) / 3.6
    dn = np.array(DEFICIENCY)
    i7 = list(f).index(1.0)
    table = np.ones((len(vn), len(dn)))
    for a, v in enumerate(vn):
        for b, d in enumerate(dn):
            r2 = ((x[:, 0] - v) / sigma[0]) ** 2 + ((x[:, 1] - d) / sigma[1]) ** 2
            om = np.exp(-0.5 * r2)
            if om.sum() < MIN_WEIGHT:
                continue
            mean = om @ L / om.sum()
            j = int(np.argmin(mean))
            if mean[j] < (1.0 - margin) * mean[i7]:
                table[a, b] = f[j]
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data")
    ap.add_argument("--sigma-speed", type=float, default=8.0, help="kernel scale in speed [km/h]")
    ap.add_argument("--sigma-deficiency", type=float, default=0.15, help="kernel scale in cant deficiency [m/s^2]")
    args = ap.parse_args(argv)
    if args.sigma_speed <= 0 or args.sigma_deficiency <= 0:
        ap.error("--sigma-speed and --sigma-deficiency must be > 0")
    rows, f, x, w = load(args.data)
    sigma = (args.sigma_speed / 3.6, args.sigma_deficiency)
    w7 = w[:, list(f).index(1.0)]
    print(f"{len(rows)} curves of the training envelope; factors {[float(q) for q in f]} x eq. 7; "
          f"eq. 7 total {w7.sum():.0f} N; kernel scales {args.sigma_speed:g} km/h, {args.sigma_deficiency:g} m/s^2")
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
            lost = int(np.sum(y > 1.05 * w7 + 20.0))
            print(f"{name.replace('_', ' ').replace('loo', 'leave one out')}: total {y.sum():.0f} N = "
                  f"{y.sum() / w7.sum():.3f} x eq. 7; lost to eq. 7 (> 5 % + 20 N) on {lost} of {len(rows)} curves")
    return 0


if __name__ == "__main__":
    sys.exit(main())
