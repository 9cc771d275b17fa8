"""The layers of the package, as pyproject.toml's import-linter contracts state them."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))

pytestmark = pytest.mark.skipif(not Path(LINT).exists(), reason="import-linter not installed (pip install -e '.[dev]')")


def _lint(cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([LINT, "--no-cache"], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_contracts_are_kept() -> None:
    r = _lint(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout


def test_an_upward_import_breaks_the_layers(tmp_path: Path) -> None:
    """A copy of the package in which the geometry layer imports the CAD layer fails the contract."""
    shutil.copytree(ROOT / "knitcad", tmp_path / "knitcad", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    spline = tmp_path / "knitcad" / "geometry" / "spline.py"
    spline.write_text(
        spline.read_text()
        + textwrap.dedent("""

        def _upward() -> None:
            from ..cad import write_step  # noqa: F401
        """)
    )
    env_path = str(tmp_path)
    r = subprocess.run(
        [LINT, "--no-cache"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": env_path, "PATH": str(Path(LINT).parent)},
    )
    assert r.returncode != 0, r.stdout
    assert "knitcad.geometry.spline -> knitcad.cad" in r.stdout
