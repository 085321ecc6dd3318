#!/usr/bin/env python
"""Mean and standard deviation over training seeds, from an irw-eval results JSON.

Controllers named ``<mode>_s<seed>`` (policy files ``agents/pretrained/seeds/<mode>_s<seed>.zip``)
are grouped by ``<mode>``; per seed the envelope totals are computed as irw-eval's summary
computes them (IRW wear summed over the curve scenarios, its ratio to ``coupled_eq7`` and to
``passive_best`` where those ran, mean restoring distance ratio on tangents, the count of
scenarios with a loss by the per-scenario rule of ``agents.evaluate.TARGET_RULES``,
derailments), then mean +- sd (sample sd, ddof 1) over the seeds; controllers without a seed
suffix (``feedback``, ...) are listed as they are::

    irw-eval --suite envelope --controllers coupled_eq7,passive_best,$(ls agents/pretrained/seeds/*.zip | paste -sd,) \
             --workers 2 --no-plots --json results/seeds.json
    python scripts/seeds_table.py results/seeds.json

Several JSON files of one suite are read as one (e.g. an experiment's seeds beside the main
job's reference rows); a controller that ran a scenario in two of them, or a scenario whose
fields differ between them, is an error.
"""
from __future__ import annotations

import argparse
import json
import re
import sys

import numpy as np


def per_controller(results):
    from agents.evaluate import _is_tangent, lost_scenarios, target_losses

    by = {}
    for r in results:
        if "error" not in r:
            by.setdefault(r["controller"], {})[r["scenario"]] = r
    losses = target_losses(results)

    def totals(c):
        rs = by[c]
        curves = [n for n, r in rs.items() if not _is_tangent(r)]
        tans = [n for n, r in rs.items() if _is_tangent(r)]
        wear = sum(rs[n]["totals"]["wear_number_total_N"] or 0.0 for n in curves)
        rest = [rs[n]["totals"]["restoring_distance_m"] for n in tans if rs[n]["totals"]["restoring_distance_m"]]
        return {"wear": wear, "restoring": float(np.mean(rest)) if rest else float("nan"),
                "derailed": sum(bool(r["totals"]["derailed"]) for r in rs.values()),
                "lost": len(lost_scenarios(losses.get(c, {}))), "n": len(rs)}

    return {c: totals(c) for c in by}


def merged_results(paths) -> list[dict]:
    """The results of several irw-eval JSON files of one suite, checked to be one suite's."""
    results, seen, fields = [], set(), {}
    for path in paths:
        try:
            doc = json.loads(open(path).read())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not readable as an irw-eval results JSON ({exc})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("results"), list):
            raise ValueError(f"{path}: no 'results' list (an irw-eval results.json)")
        for r in doc["results"]:
            key = (r["controller"], r["scenario"])
            if key in seen:
                raise ValueError(f"{path}: {r['controller']} on {r['scenario']} is in an earlier file too")
            if fields.setdefault(r["scenario"], r.get("scenario_fields")) != r.get("scenario_fields"):
                raise ValueError(f"{path}: scenario {r['scenario']} differs from the earlier file's")
            seen.add(key)
            results.append(r)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json", nargs="+", help="irw-eval results JSON (several: of one suite, read as one)")
    args = ap.parse_args(argv)
    try:
        results = merged_results(args.json)
    except ValueError as exc:
        print(f"seeds_table: {exc}", file=sys.stderr)
        return 2
    tot = per_controller(results)
    if "coupled_eq7" not in tot:
        print("seeds_table: the results need coupled_eq7 (the reference)", file=sys.stderr)
        return 2
    groups = {}
    for c in tot:
        m = re.fullmatch(r"(.+)_s(\d+)", c)
        if m:
            groups.setdefault(m.group(1), []).append(c)
    if not groups:
        print("seeds_table: no controller named <mode>_s<seed>", file=sys.stderr)
        return 2
    ref, best = tot["coupled_eq7"], tot.get("passive_best")

    def ms(xs, spec):
        xs = np.asarray(xs, float)
        sd = xs.std(ddof=1) if xs.size > 1 else float("nan")
        return f"{spec.format(xs.mean())} ± {spec.format(sd)}"

    print(f"| controller | seeds | wear total, curves [N] | vs eq. 7 | vs passive_best | restoring vs eq. 7 | "
          f"scenarios with a loss (of {ref['n']}) | derailed |")
    print("|---|---|---|---|---|---|---|---|")
    def vs_best(w):
        return f"{w / best['wear']:.3f}" if best else "–"

    seeded = {c for cs in groups.values() for c in cs}
    singles = [("coupled_eq7", ref), ("passive_best", best)]
    singles += [(c, tot[c]) for c in sorted(tot) if c not in seeded and c not in ("coupled_eq7", "passive_best")]
    for name, c in singles:
        if c is not None:
            print(f"| {name} | – | {c['wear']:.0f} | {c['wear'] / ref['wear']:.3f} | {vs_best(c['wear'])} | "
                  f"{c['restoring'] / ref['restoring']:.3f} | {c['lost']} | {c['derailed']} |")
    for g, cs in sorted(groups.items()):
        rows = [tot[c] for c in sorted(cs)]
        print(f"| {g} | {len(rows)} | {ms([r['wear'] for r in rows], '{:.0f}')} | "
              f"{ms([r['wear'] / ref['wear'] for r in rows], '{:.3f}')} | "
              + (f"{ms([r['wear'] / best['wear'] for r in rows], '{:.3f}')} | " if best else "– | ")
              + f"{ms([r['restoring'] / ref['restoring'] for r in rows], '{:.3f}')} | "
              f"{ms([r['lost'] for r in rows], '{:.1f}')} | {ms([r['derailed'] for r in rows], '{:.1f}')} |")
        for c, r in zip(sorted(cs), rows):
            print(f"|   {c} | 1 | {r['wear']:.0f} | {r['wear'] / ref['wear']:.3f} | "
                  + f"{vs_best(r['wear'])} | "
                  + f"{r['restoring'] / ref['restoring']:.3f} | {r['lost']} | {r['derailed']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
