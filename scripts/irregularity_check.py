#!/usr/bin/env python
"""Irregularity levels against the track-class limits they stand for.

For every level of irw_gym.physics.track: standard deviation of the synthesized gauge and
cross-level deviations (wavelengths 1-80 m) and, per kilometre, the narrowest gauge and the
largest |cross-level|, averaged over seeds, and the same for the alignment (the plan-view
shift of the track centre line, which the divergence guard measures from); for the FRA classes beside the limits of the US
Track Safety Standards, 49 CFR 213.53 (gauge: 4 ft 8 in minimum for every class, i.e. at most
12.7 mm narrow; maximum by class) and 213.63 (cross-level deviation on tangent track by class).
Also the same numbers for the gauge spectrum of the FRA form 4 k A_v Wc^2/((W^2+Wc^2)(W^2+Ws^2))
that irregularity_psd does NOT use for gauge (see its docstring).

    python scripts/irregularity_check.py [--seeds 20]
"""
from __future__ import annotations

import argparse

import numpy as np

from irw_gym.physics import track as T
from irw_gym.physics.track import IRREGULARITY_LEVELS, synthesize_irregularities

INCH_MM = 25.4
#: 49 CFR 213.53: minimum gauge 4 ft 8 in for every class (12.7 mm below 4 ft 8.5 in) [mm]
GAUGE_NARROW_LIMIT_MM = 0.5 * INCH_MM
#: 49 CFR 213.63: cross-level deviation from zero on tangent track, classes 1..6 [mm]
CROSS_LEVEL_LIMIT_MM = {1: 3.0 * INCH_MM, 2: 2.0 * INCH_MM, 3: 1.75 * INCH_MM, 4: 1.25 * INCH_MM,
                        5: 1.0 * INCH_MM, 6: 0.5 * INCH_MM}


def per_km_stats(level: str, seeds: int) -> dict[str, float]:
    """Means over ``seeds`` 1 km realisations: sigma and per-km extremes [mm]."""
    rows = []
    for seed in range(seeds):
        irr = synthesize_irregularities(level, 1000.0, seed=seed, taper_m=0.0)
        rows.append((irr.gauge_m.std(), irr.gauge_m.min(), irr.cross_level_m.std(), np.abs(irr.cross_level_m).max(),
                     irr.alignment_m.std(), np.abs(irr.alignment_m).max()))
    g_sd, g_min, x_sd, x_max, a_sd, a_max = (1e3 * float(np.mean(c)) for c in zip(*rows))
    return {"gauge_sigma_mm": g_sd, "gauge_narrowest_mm": g_min, "cross_level_sigma_mm": x_sd,
            "cross_level_max_mm": x_max, "alignment_sigma_mm": a_sd, "alignment_max_mm": a_max}


def rejected_fra_gauge(level: str, seeds: int, length_m: float = 1000.0, ds: float = 0.1) -> tuple[float, float]:
    """(sigma, mean narrowest per km) [mm] of a gauge synthesized from the FRA form
    4 k A_v Wc^2/((W^2 + Wc^2)(W^2 + Ws^2)) over 1-80 m wavelengths (random phases, as
    synthesize_irregularities)."""
    p = T._FRA_LEVELS[level]
    n = int(round(length_m / ds)) + 1
    dw = 2.0 * np.pi / (n * ds)
    w = np.arange(n // 2 + 1) * dw
    band = (w >= 2 * np.pi / 80.0) & (w <= 2 * np.pi / 1.0)
    S = T._CM2 * 4.0 * T._FRA_K * p["A_v"] * T._FRA_OMEGA_C**2 / ((w**2 + T._FRA_OMEGA_C**2) * (w**2 + p["omega_s"]**2))
    amp = np.where(band, np.sqrt(2.0 * S * dw), 0.0)
    sd, mn = [], []
    for seed in range(seeds):
        z = np.fft.irfft(0.5 * n * amp * np.exp(1j * np.random.default_rng(seed).uniform(0, 2 * np.pi, w.size)), n=n)
        sd.append(z.std())
        mn.append(z.min())
    return 1e3 * float(np.mean(sd)), 1e3 * float(np.mean(mn))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    print(f"{'level':9s} {'gauge sd':>9s} {'narrowest/km':>13s} {'213.53':>7s} {'x-level sd':>11s} "
          f"{'max/km':>7s} {'213.63':>7s} {'align sd':>9s} {'max/km':>7s}   [mm]")
    for level in IRREGULARITY_LEVELS[1:]:
        st = per_km_stats(level, args.seeds)
        cls = int(level[-1]) if level.startswith("fra") else None
        lim_g = f"{-GAUGE_NARROW_LIMIT_MM:7.1f}" if cls else f"{'':7s}"
        lim_x = f"{CROSS_LEVEL_LIMIT_MM[cls]:7.1f}" if cls else f"{'':7s}"
        print(f"{level:9s} {st['gauge_sigma_mm']:9.2f} {st['gauge_narrowest_mm']:13.1f} {lim_g} "
              f"{st['cross_level_sigma_mm']:11.2f} {st['cross_level_max_mm']:7.1f} {lim_x} "
              f"{st['alignment_sigma_mm']:9.2f} {st['alignment_max_mm']:7.1f}")
    print("\nthe FRA form 4 k A_v Wc^2/((W^2+Wc^2)(W^2+Ws^2)) applied to gauge (not used):")
    for c in range(1, 7):
        sd, mn = rejected_fra_gauge(f"fra-{c}", args.seeds)
        print(f"fra-{c}     gauge sd {sd:6.2f} mm, narrowest per km {mn:6.1f} mm (213.53: {-GAUGE_NARROW_LIMIT_MM:.1f})")


if __name__ == "__main__":
    main()
