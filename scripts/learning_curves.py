#!/usr/bin/env python
"""Learning curves over seeds: the training reward and the validation envelope score against
env steps, mean +- sd over the seeds of each action mode, from the runs' validation.jsonl
(agents/validation.py). A policy that decides every n env steps (``residual_hold_steps`` in the
run's config.yaml) counts n env steps per SB3 timestep and its reward per decision is divided
by n, so that runs of either kind share both axes. A run continued with ``irw-train --resume``
is drawn with the runs it continued (``stages``). Writes docs/figures/learning_curves.png
(refuses to overwrite without --force) and prints the table of the last evaluation.

    python scripts/learning_curves.py --runs torque=runs/env_torque_s0,runs/env_torque_s1,... \\
                                      --runs stiffness=runs/env_stiffness_s0,... [--out PATH] [--force]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "learning_curves.png"


def stages(run: Path) -> list[Path]:
    """The run folders of a training continued with ``irw-train --resume``, oldest first: the
    shipped layout's ``<run>/resumed_from/`` (scripts/ship_seeds.py), else the run folder of the
    model named by ``resumed_from`` in the run's train_info.json if it is one (has a
    validation.jsonl), else the run alone."""
    from agents.train import predecessor_run

    if (run / "resumed_from").is_dir():
        return stages(run / "resumed_from") + [run]
    prev = predecessor_run(run)
    return [run] if prev is None else stages(prev) + [run]


def read(run: Path) -> list[dict]:
    """The validation lines of a run and of the runs it continued, in order of timesteps."""
    out: list[dict] = []
    for stage in stages(run):
        p = stage / "validation.jsonl"
        if not p.is_file():
            raise SystemExit(f"learning_curves: error: {p} not found (a run of irw-train with a validation section)")
        for line in p.read_text().splitlines():
            if line.strip():
                doc = json.loads(line)
                if not out or doc["timesteps"] > out[-1]["timesteps"]:
                    out.append(doc)
    return out


def hold_steps(run: Path) -> int:
    """Env steps per SB3 timestep of a run: its resolved config's ``residual_hold_steps`` (1 if
    absent or if the run has no config.yaml)."""
    import yaml

    p = run / "config.yaml"
    cfg = yaml.safe_load(p.read_text()) if p.is_file() else {}
    return int((cfg or {}).get("residual_hold_steps") or 1)


def reward_per_step(run: Path, bins: np.ndarray) -> np.ndarray:
    """Training reward per agent step of the episodes that ended in each interval (bins[i-1],
    bins[i]] of timesteps (SB3 Monitor files of the run and of the runs it continued, each
    continuation counted from its predecessor's last timestep; the envs step in lockstep, so an
    episode's end is n_envs x its env's cumulative steps). Per step, so that episodes of
    different lengths (short ones end first) do not bias it. NaN where no episode ended."""
    import csv

    ends, rs, ls = [], [], []
    start = 0
    for stage in stages(run):
        files = sorted((stage / "monitor").glob("*.monitor.csv"))
        if not files:
            raise SystemExit(f"learning_curves: error: no monitor files in {stage / 'monitor'}")
        for f in files:
            rows = list(csv.DictReader(line for line in f.read_text().splitlines() if not line.startswith("#")))
            cum = np.cumsum([int(r["l"]) for r in rows]) * len(files)
            ends += list(start + cum)
            rs += [float(r["r"]) for r in rows]
            ls += [int(r["l"]) for r in rows]
        start = read(stage)[-1]["timesteps"]
    ends, rs, ls = np.array(ends), np.array(rs), np.array(ls)
    out = np.full(len(bins), np.nan)
    for i in range(1, len(bins)):
        sel = (ends > bins[i - 1]) & (ends <= bins[i])
        if sel.any():
            out[i] = rs[sel].sum() / ls[sel].sum()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", action="append", required=True, help="MODE=RUN_DIR,RUN_DIR,... (repeatable)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    from irw_gym.cli.outputs import OutputError, atomic_path, check_output_file

    try:
        check_output_file(args.out, args.force, "--out")
    except OutputError as exc:
        print(f"learning_curves: error: {exc}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    print("| mode | seeds | env steps | validation score (mean +- sd) | training reward per env step, last interval (mean +- sd) |")
    print("|---|---|---|---|---|")
    for spec in args.runs:
        mode, _, dirs = spec.partition("=")
        paths = [Path(d) for d in dirs.split(",") if d]
        runs = [read(p) for p in paths]
        holds = {hold_steps(p) for p in paths}
        if len(holds) != 1:
            print(f"learning_curves: error: {mode}: runs with different residual_hold_steps {sorted(holds)}",
                  file=sys.stderr)
            return 2
        hold = holds.pop()
        n = min(len(r) for r in runs)
        t = np.array([r[i]["timesteps"] for i in range(n) for r in runs[:1]])
        score = np.array([[r[i]["score_mean"] for i in range(n)] for r in runs])
        rew = np.array([reward_per_step(p, t) for p in paths]) / hold
        t = t * hold
        # reward: intervals of at least half the validation period (the end of a run adds a short one)
        wide = np.flatnonzero(np.diff(t) >= 0.5 * (t[1] - t[0])) + 1
        for ax, y, cols in ((ax_r, rew, wide), (ax_s, score, slice(None))):
            m, s = y[:, cols].mean(axis=0), y[:, cols].std(axis=0)
            line, = ax.plot(t[cols], m, marker="o", label=f"{mode} ({len(runs)} seeds)")
            ax.fill_between(t[cols], m - s, m + s, color=line.get_color(), alpha=0.2)
        print(f"| {mode} | {len(runs)} | {int(t[-1])} | {score[:, -1].mean():.3f} +- {score[:, -1].std():.3f} | "
              f"{np.nanmean(rew[:, wide[-1]]):.3f} +- {np.nanstd(rew[:, wide[-1]]):.3f} |")
    ax_r.set(xlabel="env steps", ylabel="reward per env step", title="training reward (episodes ended in each interval)")
    ax_s.set(xlabel="env steps", ylabel="mean composite score (lower is better)",
             title="validation score (6 envelope scenarios)")
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Learning curves, mean +- sd over seeds (validation at step 0: the untrained policy, about the residual base)")
    fig.tight_layout()
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
