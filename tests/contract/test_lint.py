"""Lint (pyflakes) over the whole code base: unused imports and names, undefined names."""
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_pyflakes_finds_nothing():
    pytest.importorskip("pyflakes")
    p = subprocess.run([sys.executable, "-m", "pyflakes", "interfaces", "sim", "flight", "ground", "tools", "tests"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
