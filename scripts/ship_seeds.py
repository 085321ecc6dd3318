#!/usr/bin/env python
"""Ship the policies of a multi-seed training: every seed and, as the mode's named policy, the
median seed.

For each mode, the runs ``<log-folder>/<mode>_s<seed>`` (irw-train with a ``validation``
section) are copied to ``agents/pretrained/seeds/learned_<mode>_s<seed>.zip`` (the policy) and
``agents/pretrained/seeds/learned_<mode>_s<seed>/`` (``validation.jsonl``, ``train_info.json``,
``command.txt``, ``config.yaml``, ``monitor/``: the learning curve and how it was made). The seeds are ranked
by the mean validation score of their final evaluation (validation scenarios, not the
envelope suite); the median one is copied to ``agents/pretrained/learned_<mode>.zip``. Never a
pick of the best. Existing files are replaced only with ``--force``::

    python scripts/ship_seeds.py --log-folder runs/envelope --mode torque --mode stiffness [--force]
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"
FILES = ("validation.jsonl", "train_info.json", "config.yaml")


def portable_command(text: str) -> str:
    """The run's irw-train command without the machine's paths: the log folder as ``runs/envelope``
    and no ``# cwd`` / ``# python`` lines."""
    line = text.splitlines()[0]
    return re.sub(r"--log-folder \S+", "--log-folder runs/envelope", line) + "\n"


def scrub_zip(src: Path, dst: Path) -> None:
    """Copy an SB3 policy zip with its TensorBoard log path (a path of the training machine,
    unused when loading) set to null."""
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                doc = json.loads(data)
                doc["tensorboard_log"] = None
                data = json.dumps(doc, indent=4).encode()
            zout.writestr(item, data)


def final_score(run: Path) -> float:
    lines = [json.loads(x) for x in (run / "validation.jsonl").read_text().splitlines() if x.strip()]
    return float(lines[-1]["score_mean"])


def seed_of(run: Path) -> str:
    """The seed of a run folder named ``<mode>_s<seed>``."""
    return run.name.rsplit("_s", 1)[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--log-folder", required=True, type=Path)
    ap.add_argument("--mode", action="append", required=True, help="torque, stiffness (repeatable)")
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    plan = []
    for mode in args.mode:
        runs = sorted((p for p in args.log_folder.glob(f"{mode}_s*") if re.fullmatch(rf"{mode}_s\d+", p.name)),
                      key=lambda p: int(seed_of(p)))
        missing = [str(p) for p in runs if not (p / "model.zip").is_file() or not (p / "validation.jsonl").is_file()]
        if len(runs) < 3 or missing:
            print(f"ship_seeds: error: mode {mode}: need >= 3 finished runs {mode}_s<seed> with model.zip and "
                  f"validation.jsonl in {args.log_folder} (found {len(runs)}; incomplete: {missing})", file=sys.stderr)
            return 2
        scores = {p: final_score(p) for p in runs}
        ranked = sorted(runs, key=lambda p: scores[p])
        median = ranked[(len(ranked) - 1) // 2]
        plan.append((mode, runs, scores, median))
    targets = [PRETRAINED / "seeds" / f"learned_{m}_s{seed_of(p)}.zip" for m, rs, _, _ in plan for p in rs]
    targets += [PRETRAINED / f"learned_{m}.zip" for m, *_ in plan]
    if not args.force and any(t.exists() for t in targets):
        print(f"ship_seeds: error: {[str(t.relative_to(ROOT)) for t in targets if t.exists()]} exist; pass --force "
              "to replace them", file=sys.stderr)
        return 2
    for mode, runs, scores, median in plan:
        for p in runs:
            name = f"learned_{mode}_s{seed_of(p)}"
            (PRETRAINED / "seeds" / name).mkdir(parents=True, exist_ok=True)
            scrub_zip(p / "model.zip", PRETRAINED / "seeds" / f"{name}.zip")
            (PRETRAINED / "seeds" / name / "command.txt").write_text(portable_command((p / "command.txt").read_text()))
            for f in FILES:
                if (p / f).is_file():
                    shutil.copyfile(p / f, PRETRAINED / "seeds" / name / f)
            if (p / "monitor").is_dir():
                shutil.copytree(p / "monitor", PRETRAINED / "seeds" / name / "monitor", dirs_exist_ok=True)
            print(f"{name}: final validation score {scores[p]:.4f}" + ("  <- median: shipped as "
                                                                         f"learned_{mode}.zip" if p == median else ""))
        scrub_zip(median / "model.zip", PRETRAINED / f"learned_{mode}.zip")
    return 0


if __name__ == "__main__":
    sys.exit(main())
