"""Where fast mode spends its time, per controller pairing: a `perf` profile by shared object.

    .venv/bin/python benchmarks/profile_laws.py smc+gftsmc-qr gftsm-any+gftsmc-qr [...]

Each pairing runs 1,024 ten-second `thesis-disturbed` runs in fast mode, serially, in a child
process under `perf record` (user-space cycles, after a warm-up that compiles), and the samples
are split into libm (scalar calls: atan, exp, pow), libmvec (the vectorised calls) and the rest
(numba's compiled loop; Python and NumPy around it). A law whose values must stay libm's — so
that every result stays bit-identical to the record made before fast mode existed — calls libm
once per lane, and those calls do not vectorise: their share of the exact loop's time bounds
fast mode's speed-up by Amdahl's law, whatever the rest gains. `run_all.py --only laws` calls
this for the pairings below 2.5x and renders the table in docs/performance.md.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = """
import sys, time
from ddmr import controller_config, load_scenario, simulate_batch
name, mode, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
sc = load_scenario("thesis-disturbed")
sc = sc.model_copy(update={"controller": controller_config(name)})
variations = [{"initial.x": 0.01 * i, "seed": i} for i in range(n)]
simulate_batch(sc, variations[:64], mode=mode, workers=1)  # compile, warm up
open(sys.argv[4], "w").write("go")
time.sleep(0.5)
simulate_batch(sc, variations, mode=mode, workers=1)
"""


def _classify(dso: str) -> str:
    if "libmvec" in dso:
        return "libmvec"
    if "libm." in dso or dso.startswith("libm-"):
        return "libm"
    return "rest"


def profile(name: str, mode: str = "fast", n: int = 1024) -> dict | None:
    """Shares of user-space samples by group for one pairing, or None where perf is missing."""
    if shutil.which("perf") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        script, ready, data = tmp / "child.py", tmp / "ready", tmp / "perf.data"
        script.write_text(CHILD)
        child = subprocess.Popen([sys.executable, str(script), name, mode, str(n), str(ready)],
                                 env=dict(os.environ, MPLBACKEND="Agg"))
        while not ready.exists() and child.poll() is None:
            subprocess.run(["sleep", "0.1"])
        rec = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock:u", "-F", "2000",
                                "-p", str(child.pid), "-o", str(data)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        child.wait()
        rec.wait()
        report = subprocess.run(["perf", "report", "-i", str(data), "--stdio", "--sort", "dso,sym",
                                 "--percent-limit", "0", "-q", "-F", "overhead,dso,sym"],
                                capture_output=True, text=True).stdout
    shares: dict[str, float] = {"libm": 0.0, "libmvec": 0.0, "rest": 0.0}
    top_libm: dict[str, float] = {}
    for line in report.splitlines():
        parts = line.split()
        if len(parts) < 3 or not parts[0].endswith("%"):
            continue
        pct, dso, sym = float(parts[0][:-1]), parts[1], " ".join(parts[2:])
        group = _classify(dso)
        shares[group] += pct
        if group == "libm":
            key = sym.replace("[.] ", "")
            top_libm[key] = top_libm.get(key, 0.0) + pct
    total = sum(shares.values()) or 1.0
    return {"mode": mode, "runs": n, **{k: v / total for k, v in shares.items()},
            "libm_functions": dict(sorted(top_libm.items(), key=lambda kv: -kv[1])[:4])}


def main() -> None:
    out = {}
    for name in sys.argv[1:]:
        out[name] = {mode: profile(name, mode) for mode in ("exact", "fast")}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
