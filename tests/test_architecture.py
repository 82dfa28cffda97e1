"""The package keeps its shape: import layers (import-linter contracts in pyproject.toml), small
modules and functions, no import-time side effects, a light ``import ddmr``."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "ddmr"
ROOT = SRC.parents[1]
# functions and files allowed beyond the limits, with docs/architecture.md saying why
LONG_FUNCTIONS = {("kernel/model/derivation.py", "derive")}
LONG_FILES = {"kernel/loop.py": 700}
MAX_FILE_LINES = 400
MAX_FUNCTION_LINES = 80


def test_import_layers_hold():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    out = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "BROKEN" not in out.stdout and out.stdout.count("KEPT") >= 2


def test_files_and_functions_stay_small():
    too_long = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > LONG_FILES.get(rel, MAX_FILE_LINES):
            too_long.append(f"{rel}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and (rel, node.name) not in LONG_FUNCTIONS:
                    too_long.append(f"{rel}:{node.lineno} {node.name}: {n} lines")
    assert not too_long, too_long


@pytest.mark.parametrize("module", ["ddmr", "ddmr.cli", "ddmr.config", "ddmr.studies.reproduce",
                                    "ddmr.studies.compare", "ddmr.studies.sweep"])
def test_importing_changes_nothing_and_loads_only_what_it_needs(module):
    """No backend switch, no numba or matplotlib for the package, the CLI or the configuration;
    studies load their heavy libraries only when they run."""
    code = (f"import sys, matplotlib; before = matplotlib.rcParams._get_backend_or_none(); "
            f"import {module}; "
            f"print(matplotlib.rcParams._get_backend_or_none() == before, "
            f"'numba' in sys.modules, 'matplotlib.pyplot' in sys.modules, "
            f"'pandas' in sys.modules, 'dask' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env={"PATH": "/usr/bin:/bin", "HOME": str(Path.home())})
    assert out.returncode == 0, out.stderr
    same_backend, numba, pyplot, pandas, dask = out.stdout.split()
    assert same_backend == "True" and pyplot == "False" and dask == "False"
    if module in ("ddmr", "ddmr.cli", "ddmr.config"):
        assert numba == "False" and pandas == "False"
