#!/usr/bin/env python
"""Write the envelope evaluation suite (irw_gym/configs/eval/envelope.yaml) from the operating
envelope (irw_gym/configs/envelope.yaml): a fixed-seed Latin-hypercube design over the
envelope's unit cube plus its corners (irw_gym.envs.envelope.Envelope.design), rounded to
readable values. Irregularity seeds come from [2^30, 2^31 - 1), disjoint from the training
sampler's [0, 2^30).

    python scripts/make_envelope_suite.py [--n 44] [--seed 2026] [--no-corners] [--out PATH] [--force]

Another ``--seed`` with ``--no-corners`` and an ``--out`` outside the package gives a second,
independent draw from the same envelope (the README's held-out check).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from irw_gym.cli.outputs import OutputError, atomic_write, check_output_file
from irw_gym.envs.envelope import ENVELOPE_FILE, Envelope
from irw_gym.physics.scenario import Scenario

OUT = Path(__file__).resolve().parents[1] / "irw_gym" / "configs" / "eval" / "envelope.yaml"
#: decimals kept per Scenario field (the suite lists plain readable numbers)
ROUND = {"radius_m": 1, "speed_kmh": 1, "cant_mm": 0, "tangent_m": 1, "transition_m": 1, "curve_m": 1,
         "tangent_after_m": 1, "middle_tangent_m": 1, "initial_offset_m": 4, "friction": 2}


def _sig(x: float, digits: int = 4) -> float:
    return float(f"{x:.{digits}g}")


def entry(sc: Scenario) -> dict:
    """A suite entry: the scenario's fields that matter for its track kind, rounded."""
    d = sc.to_dict()
    keep = ["name", "track", "speed_kmh", "initial_offset_m", "friction", "irregularity", "seed"]
    if sc.track == "tangent":
        keep += ["tangent_m"]
    else:
        keep += ["radius_m", "hand", "cant_mm", "tangent_m", "transition_m", "curve_m", "tangent_after_m"]
        if sc.track == "s-curve":
            keep += ["middle_tangent_m"]
    out = {}
    for k in keep:
        v = d[k]
        if k in ROUND:
            v = round(float(v), ROUND[k])
        if k == "seed" and sc.irregularity == "none":
            continue
        out[k] = v
    if sc.vehicle_overrides:
        out["vehicle_overrides"] = {k: _sig(v) for k, v in sc.vehicle_overrides.items()}
    Scenario.from_dict(out)  # still a valid scenario after rounding
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=44, help="Latin-hypercube points (the corners come on top)")
    ap.add_argument("--seed", type=int, default=2026, help="seed of the design")
    ap.add_argument("--no-corners", action="store_true", help="the design points only")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--force", action="store_true", help="replace the suite file")
    args = ap.parse_args(argv)
    try:
        check_output_file(args.out, args.force, "--out")
    except OutputError as exc:
        print(f"make_envelope_suite: error: {exc}", file=sys.stderr)
        return 2
    env = Envelope.load(ENVELOPE_FILE)
    scenarios = env.design(args.n, args.seed, corners=not args.no_corners)
    corners = f" plus its {len(scenarios) - args.n} corners" if len(scenarios) > args.n else ""
    doc = {
        "name": "envelope" if args.out == OUT else args.out.stem,
        "description": (f"{args.n} scenarios of a Latin-hypercube design (seed {args.seed}) over the operating "
                        f"envelope of irw_gym/configs/envelope.yaml{corners} "
                        "(scripts/make_envelope_suite.py); plant deviations as vehicle_overrides, irregularity "
                        "seeds disjoint from the training sampler's."),
        "scenarios": [entry(sc) for sc in scenarios],
    }
    cmd = f"python scripts/make_envelope_suite.py --n {args.n} --seed {args.seed}" + (" --no-corners" if args.no_corners else "")
    header = (("# The envelope evaluation suite of irw-eval (--suite envelope)." if args.out == OUT else
               "# A draw from the operating envelope for irw-eval --suite FILE.") + " Generated, do not edit:\n"
              f"#   {cmd}{'' if args.out == OUT else ' --out ' + str(args.out)} --force\n"
              "# Dimensions and ranges: irw_gym/configs/envelope.yaml, docs/envelope.md.\n")
    atomic_write(args.out, header + yaml.safe_dump(doc, sort_keys=False, width=120))
    print(f"wrote {args.out} ({len(scenarios)} scenarios: {args.n} design points{corners})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
