"""docs/tutorial.md works as written: every ```bash and ```python block, in order, in one fresh
directory (installation lines aside), exits 0 and leaves the files its ``# writes:`` lines
name."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"

_BLOCK = re.compile(r"^```(bash|python)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
_INSTALL = re.compile(r"\bpip install\b|-m venv\b")
_WRITES = re.compile(r"^# writes: (.+)$", re.M)


def tutorial_blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of each bash/python block, with the installation lines left out."""
    blocks = []
    for lang, code in _BLOCK.findall(text):
        if lang == "bash":
            code = "\n".join(line for line in code.splitlines() if not _INSTALL.search(line))
        if code.strip():
            blocks.append((lang, code))
    return blocks


def test_block_parser():
    text = ("```bash\npython3 -m venv .venv && pip install .\nddmr scenarios\n```\n"
            "```python\nprint(1)\n```\n```\nnot run\n```\n"
            "```bash\npip install '.[export]'\n```\n")
    assert tutorial_blocks(text) == [("bash", "ddmr scenarios"), ("python", "print(1)\n")]
    assert _WRITES.findall("x\n# writes: a/b c\n") == ["a/b c"]


@pytest.fixture(scope="module")
def env():
    env = dict(os.environ)
    # the interpreter running the tests provides `python` and `ddmr`
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


def test_tutorial_runs_as_written(tmp_path, env):
    blocks = tutorial_blocks(TUTORIAL.read_text(encoding="utf-8"))
    assert sum(lang == "bash" for lang, _ in blocks) >= 8
    promised = []
    for number, (lang, code) in enumerate(blocks, start=1):
        if lang == "bash":
            argv = ["bash", "-e", "-o", "pipefail", "-c", code]
        else:
            argv = [sys.executable, "-c", code]
        proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, (f"block {number} ({lang}) exited {proc.returncode}:\n"
                                      f"{code}\n--- stderr:\n{proc.stderr[-3000:]}")
        for line in _WRITES.findall(code):
            for name in line.split():
                path = tmp_path / name
                assert path.is_file() and path.stat().st_size > 0, (
                    f"block {number} promised {name}, which is missing or empty")
                promised.append(name)
    # the steps the tutorial promises: a run, a scenario, a comparison, a sweep, exports, figure
    for name in ("runs/first/result.h5", "runs/my-robot/summary.json",
                 "runs/compare/comparison.csv", "runs/sweep/runs.parquet", "my-robot.mcap",
                 "runs/my-robot/result.mat", "my-figure.png"):
        assert name in promised
    assert (tmp_path / "my-figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
