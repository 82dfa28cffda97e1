"""Start-up: a first `ddmr run` on an empty numba cache in a fresh virtualenv, warm commands,
and the floor numba itself sets (a one-function cached program), each timed as a child process
beside `python -c "import numpy"`."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import venv
from pathlib import Path

from common import median, run_timed

ROOT = Path(__file__).resolve().parents[1]
NUMBA_FLOOR = ("from numba import njit\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n")


def _fresh_venv(where: Path) -> Path:
    venv.EnvBuilder(with_pip=True).create(where)
    py = where / "bin" / "python"
    subprocess.run([py, "-m", "pip", "install", "--quiet", str(ROOT)], check=True,
                   capture_output=True)
    return py


def run(repeats: int, quick: bool) -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        py = _fresh_venv(tmp / "venv") if not quick else Path(sys.executable)
        ddmr = [str(py), "-m", "ddmr"]
        base_env = dict(os.environ, MPLBACKEND="Agg")
        cold = []
        for k in range(3 if not quick else 1):
            env = dict(base_env, NUMBA_CACHE_DIR=str(tmp / f"cold{k}"))
            r = run_timed(ddmr + ["run", "--no-figures", "--out", str(tmp / f"r{k}")], env=env,
                          cwd=tmp)
            if r["returncode"] != 0:
                raise RuntimeError(r["stderr"])
            cold.append(r)
        out["cold_first_run"] = {"median_s": median([r["wall_s"] for r in cold]),
                                 "runs": [r["wall_s"] for r in cold],
                                 "max_rss_kb": median([r["max_rss_kb"] for r in cold]),
                                 "notice": cold[0]["stderr"].strip()}
        warm_env = dict(base_env, NUMBA_CACHE_DIR=str(tmp / "cold0"))
        (tmp / "floor.py").write_text(NUMBA_FLOOR)
        cases = {
            "import numpy": [str(py), "-c", "import numpy"],
            "numba floor (one cached function)": [str(py), "-c", "import floor; floor.f(1.0)"],
            "ddmr --help": ddmr + ["--help"],
            "ddmr run --no-figures (warm)": ddmr + ["run", "--no-figures", "--out",
                                                    str(tmp / "warm")],
        }
        for label, cmd in cases.items():
            run_timed(cmd, env=warm_env, cwd=tmp)  # warm the page cache (and numba's)
            walls = [run_timed(cmd, env=warm_env, cwd=tmp)["wall_s"] for _ in range(repeats)]
            out[label] = {"median_s": median(walls), "n": repeats}
        if not quick:
            env = dict(base_env, NUMBA_CACHE_DIR=str(tmp / "compare"))
            r = run_timed(ddmr + ["compare", "thesis", "--out", str(tmp / "cmp")], env=env,
                          cwd=tmp, timeout=7200)
            out["cold ddmr compare thesis"] = {"wall_s": r["wall_s"],
                                               "returncode": r["returncode"]}
    numpy_s = out["import numpy"]["median_s"]
    for label in cases:
        out[label]["ratio_to_import_numpy"] = out[label]["median_s"] / numpy_s
    return out


def render(r: dict) -> list[str]:
    c = r["cold_first_run"]
    lines = ["## Start-up", "",
             f"First `ddmr run --no-figures` in a fresh virtualenv with an empty numba cache "
             f"(`pip install .`, then three runs each with its own empty cache): median "
             f"**{c['median_s']:.1f} s** (target ≤ 20 s; runs: "
             f"{', '.join(f'{x:.1f}' for x in c['runs'])} s), peak memory "
             f"{c['max_rss_kb'] / 1024:.0f} MiB. "
             + (f"It says on stderr: \"{c['notice']}\"" if c["notice"] else
                "Its stderr is not a terminal here, so it shows no progress line (on a terminal "
                "the compile is a progress phase with its estimate)."), "",
             "| warm command (child process) | median wall | ratio to `import numpy` |",
             "|---|---|---|"]
    for key, v in r.items():
        if "ratio_to_import_numpy" in v:
            lines.append(f"| `{key}` | {v['median_s']:.3f} s | {v['ratio_to_import_numpy']:.1f} |")
    if "cold ddmr compare thesis" in r:
        v = r["cold ddmr compare thesis"]
        lines += ["", f"`ddmr compare thesis` on an empty cache (every controller pairing "
                      f"compiled once, two worker processes): {v['wall_s']:.0f} s "
                      f"(exit {v['returncode']})."]
    return lines + [""]
