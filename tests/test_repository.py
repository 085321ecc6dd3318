"""The repository stands on its own: no path outside it, licences present, docs generated from the code,
configs inside the package, every CLI answers --version, every script --help."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".sh", ".toml", ".yaml", ".yml", ".txt", ""}


def _tracked_text_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    files = [REPO / f for f in out]
    return [f for f in files if f.is_file() and not f.is_symlink() and f.suffix in TEXT_SUFFIXES
            and "tests/data" not in f.as_posix() and f.name not in ("LICENSE", "NOTICE")]


def test_nothing_points_outside_the_repository():
    """No code, test, script or doc reads or cites the design folder beside the repository or an absolute path."""
    bad = re.compile(r"(\.\./shared|shared/design|shared/data|IRW_SHARED_DIR|/work/|/home/|/root/|/tmp/irw/)")
    hits = []
    for f in _tracked_text_files():
        if f.resolve() == Path(__file__).resolve():
            continue
        for i, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            if bad.search(line):
                hits.append(f"{f.relative_to(REPO)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_licence_files_and_metadata():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert meta["license"] == "MIT" and set(meta["license-files"]) == {"LICENSE", "NOTICE"}
    assert (REPO / "LICENSE").read_text().startswith("MIT License")
    notice = (REPO / "NOTICE").read_text()
    assert "Apache License 2.0" in notice and "MIT License" in notice


def test_configs_live_in_the_package_and_the_top_level_is_a_link():
    link = REPO / "configs"
    assert link.is_symlink() and link.resolve() == (REPO / "irw_gym" / "configs").resolve()
    from irw_gym.cli.common import CONFIG_DIR

    assert CONFIG_DIR.resolve() == (REPO / "irw_gym" / "configs").resolve()
    for sub in ("eval/default.yaml", "train/ppo_torque.yaml", "scenarios/paper_curve.yaml"):
        assert (CONFIG_DIR / sub).is_file()
    data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["irw_gym"]
    assert "configs/*/*.yaml" in data


def test_vehicle_doc_is_generated_from_params():
    p = subprocess.run([sys.executable, str(REPO / "scripts" / "vehicle_table.py"), "--check"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("module", ["irw_gym.cli.sim", "irw_gym.cli.paper", "agents.train", "agents.evaluate", "agents.sweep"])
def test_every_cli_answers_version(module):
    from irw_gym import __version__

    p = subprocess.run([sys.executable, "-m", module, "--version"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip().endswith(__version__), p.stdout + p.stderr


@pytest.mark.parametrize("script", sorted(p.name for p in (REPO / "scripts").glob("*.py")))
def test_every_script_answers_help(script):
    """Every script's --help prints its usage (argparse formats the help strings only then: a bare
    % in one is a crash that no other run shows)."""
    p = subprocess.run([sys.executable, str(REPO / "scripts" / script), "--help"], capture_output=True, text=True,
                       timeout=120, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert p.returncode == 0 and "usage:" in p.stdout, p.stdout + p.stderr
