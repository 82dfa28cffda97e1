"""ddmr's benchmarks, one command:

    .venv/bin/python benchmarks/run_all.py --write docs/performance.md

Sections (``--only a,b``): ``single`` (single runs against independent peers, long-run memory),
``laws`` (fast mode against the exact loop for every controller pairing), ``batch``
(throughput by size), ``sweep`` (a sweep end to end against the batch kernel), ``startup``
(cold and warm start, in a fresh virtualenv), ``app`` (the browser app's redraw time, from
tests/test_app.py in headless Chromium), ``mpc`` (the MPC's solve times by horizon, interpreted and
JIT-compiled). Each number is a median of the stated timed runs
after a warm-up; ratios are taken in one process (or from child processes timed one after the
other). ``--quick`` shrinks every case for a smoke test. Raw numbers go to
``benchmarks/results.json``; ``--render-only`` rewrites the Markdown from it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_app  # noqa: E402
import bench_batch  # noqa: E402
import bench_laws  # noqa: E402
import bench_mpc  # noqa: E402
import bench_single  # noqa: E402
import bench_startup  # noqa: E402
import bench_sweep  # noqa: E402
from common import machine  # noqa: E402

SECTIONS = {"single": bench_single, "laws": bench_laws, "batch": bench_batch,
            "sweep": bench_sweep, "startup": bench_startup, "app": bench_app, "mpc": bench_mpc}
RESULTS = HERE / "results.json"


def render(results: dict) -> str:
    info = results.get("machine", {})
    lines = ["# Performance", "",
             f"Produced by `{results.get('command', 'benchmarks/run_all.py')}`; the numbers of "
             f"each section come from its last run (dates below). Timings on this shared 2-core "
             f"machine drift by tens of per cent within minutes: compare ratios taken in one run, "
             f"not absolute times across runs.", "", "## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in info.items()] + [""]
    for name, module in SECTIONS.items():
        if name in results:
            lines += [f"<!-- section {name}: {results['dates'].get(name, '')} -->"]
            lines += module.render(results[name])
    lines += ["Raw numbers: `benchmarks/results.json`.", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default=",".join(SECTIONS))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--write", type=Path)
    parser.add_argument("--render-only", action="store_true")
    args = parser.parse_args()
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results.setdefault("dates", {})
    if not args.render_only:
        results["machine"] = machine()
        results["command"] = "benchmarks/run_all.py " + " ".join(sys.argv[1:])
        for name in args.only.split(","):
            t0 = time.perf_counter()
            results[name] = SECTIONS[name].run(args.repeats, args.quick)
            results["dates"][name] = (time.strftime("%Y-%m-%d %H:%M") +
                                      f", {time.perf_counter() - t0:.0f} s")
            RESULTS.write_text(json.dumps(results, indent=1, default=float) + "\n")
            print(f"{name}: done", file=sys.stderr)
    text = render(results)
    if args.write:
        args.write.write_text(text, encoding="utf-8")
    else:
        print(text)


if __name__ == "__main__":
    main()
