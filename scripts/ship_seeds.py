#!/usr/bin/env python
"""Ship the policies of a multi-seed training: every seed and, as the mode's named policy, the
median seed.

For each mode, the runs ``<log-folder>/<mode>_s<seed>`` (irw-train with a ``validation``
section) are copied to ``agents/pretrained/seeds/learned_<mode>_s<seed>.zip`` (the policy) and
``agents/pretrained/seeds/learned_<mode>_s<seed>/`` (``validation.jsonl``, ``train_info.json``,
``command.txt``, ``config.yaml``, ``monitor/``: the learning curve and how it was made; a run
continued with ``irw-train --resume`` brings the run it continued as ``resumed_from/``). The seeds are ranked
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
#: what copy_run writes into a seed folder (glob patterns), at its top and under resumed_from/
RECORD = (*FILES, "command.txt", "monitor/*.monitor.csv")
RECORD_PATTERNS = (*RECORD, *(f"resumed_from/**/{pat}" for pat in RECORD))


def portable_command(text: str, log_folder: str = "runs/envelope", resume: str | None = None) -> str:
    """The run's irw-train command without the machine's paths: the log folder as ``log_folder``,
    a ``--resume`` model as ``resume`` (the predecessor's model.zip under its own portable log
    folder) and no ``# cwd`` / ``# python`` lines."""
    line = re.sub(r"--log-folder \S+", f"--log-folder {log_folder}", text.splitlines()[0])
    if resume is not None:
        line = re.sub(r"--resume \S+", f"--resume {resume}", line)
    return line + "\n"


def copy_run(src: Path, dst: Path) -> str:
    """Copy a run's record (FILES, command.txt, monitor/) to ``dst``, and the run it continued,
    if any, to ``dst/resumed_from`` (recursively); return the log folder its command now names
    (``runs/envelope`` for a run from scratch, ``runs/envelope_c<k>`` for its k-th continuation)."""
    dst.mkdir(parents=True, exist_ok=True)
    from agents.train import predecessor_run

    prev = predecessor_run(src)
    if prev is None:
        folder, resume = "runs/envelope", None
    else:
        prev_folder = copy_run(prev, dst / "resumed_from")
        k = int(prev_folder.rsplit("_c", 1)[1]) + 1 if "_c" in prev_folder else 1
        folder, resume = f"runs/envelope_c{k}", f"{prev_folder}/{prev.name}/model.zip"
    (dst / "command.txt").write_text(portable_command((src / "command.txt").read_text(), folder, resume))
    for f in FILES:
        if (src / f).is_file():
            shutil.copyfile(src / f, dst / f)
    if (src / "monitor").is_dir():
        shutil.copytree(src / "monitor", dst / "monitor", dirs_exist_ok=True)
    return folder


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
    from irw_gym.cli.outputs import owned_files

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
    targets += [PRETRAINED / "seeds" / f"learned_{m}_s{seed_of(p)}" for m, rs, _, _ in plan for p in rs]
    targets += [PRETRAINED / f"learned_{m}.zip" for m, *_ in plan]
    if not args.force and any(t.exists() for t in targets):
        print(f"ship_seeds: error: {[str(t.relative_to(ROOT)) for t in targets if t.exists()]} exist; pass --force "
              "to replace them", file=sys.stderr)
        return 2
    for mode, runs, scores, median in plan:
        for p in runs:
            name = f"learned_{mode}_s{seed_of(p)}"
            for f in owned_files(PRETRAINED / "seeds" / name, RECORD_PATTERNS):
                f.unlink()  # the replaced seed's record (a --force target); other files stay
            copy_run(p, PRETRAINED / "seeds" / name)
            scrub_zip(p / "model.zip", PRETRAINED / "seeds" / f"{name}.zip")
            print(f"{name}: final validation score {scores[p]:.4f}" + ("  <- median: shipped as "
                                                                         f"learned_{mode}.zip" if p == median else ""))
        scrub_zip(median / "model.zip", PRETRAINED / f"learned_{mode}.zip")
    return 0


if __name__ == "__main__":
    sys.exit(main())
