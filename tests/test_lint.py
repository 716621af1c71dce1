"""Static check of the whole code base with ruff's pyflakes rules (``[tool.ruff]`` in
pyproject.toml): an undefined name, an unused import or a redefinition fails the suite.
(A name a test used without importing once made a test pass for the wrong reason.)"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    out = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise",
                          "app", "core", "tests", "bench"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_ruff_would_see_an_undefined_name(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    return _missing\n")
    out = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--select", "F", str(bad)],
                         capture_output=True, text=True)
    assert out.returncode == 1 and "F821" in out.stdout
