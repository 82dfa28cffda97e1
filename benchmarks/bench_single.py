"""Single runs: `simulate` against the independent numba loop and the pure-Python loop of
`peers.py` (alternated in one process), and the memory of a long run by recording policy."""

from __future__ import annotations

import os
import sys
import tempfile

from common import DDMR, alternate, median, run_timed, timed


def run(repeats: int, quick: bool) -> dict:
    import peers

    from ddmr import load_scenario, simulate

    sc = load_scenario("thesis-circle")
    out = {}
    ours, peer = alternate(lambda: simulate(sc), lambda: peers.numba_run(sc), 25)
    out["simulate_vs_numba_peer"] = {"ddmr_median_s": median(ours), "peer_median_s": median(peer),
                                     "ratio": median(ours) / median(peer), "rounds": 25}
    ours, slow = alternate(lambda: simulate(sc), lambda: peers.pure_python_run(sc),
                           3 if quick else 5)
    out["simulate_vs_pure_python"] = {"ddmr_median_s": median(ours),
                                      "peer_median_s": median(slow),
                                      "ratio": median(slow) / median(ours)}
    for name in ("thesis-circle", "open-loop-forward"):
        scenario = load_scenario(name)
        out[f"simulate {name}"] = timed(lambda: simulate(scenario), repeats)
        out[f"simulate {name} every 10th"] = timed(lambda: simulate(scenario, record=10),
                                                   repeats)
    out["long_run_memory"] = _long_run_memory(100.0 if quick else 1000.0)
    return out


def _long_run_memory(t_final: float) -> dict:
    """Peak resident memory of `ddmr run` (no figures) of a long thesis-circle run, full traces
    against every 10th sample, each in its own process."""
    res = {"t_final_s": t_final}
    with tempfile.TemporaryDirectory() as tmp:
        base = [*DDMR, "run", "thesis-circle", "--set", f"sim.t_final={t_final}",
                "--no-figures"]
        for label, extra in (("full", []), ("every_10", ["--every", "10"])):
            r = run_timed(base + extra + ["--out", os.path.join(tmp, label)])
            if r["returncode"] != 0:
                raise RuntimeError(r["stderr"])
            res[label] = {"max_rss_kb": r["max_rss_kb"], "wall_s": r["wall_s"]}
    res["ratio_every_10_to_full"] = res["every_10"]["max_rss_kb"] / res["full"]["max_rss_kb"]
    return res


def render(r: dict) -> list[str]:
    p, q = r["simulate_vs_numba_peer"], r["simulate_vs_pure_python"]
    lines = ["## Single runs", "",
             "| case | median wall | timed runs |", "|---|---|---|"]
    for key, v in r.items():
        if key.startswith("simulate ") and "median_s" in v:
            lines.append(f"| `{key}` | {v['median_s'] * 1e3:.2f} ms | {v['n']} |")
    lines += ["",
              f"`simulate` of the 10 s `thesis-circle` run against the independent numba loop of "
              f"`benchmarks/peers.py` (same equations, no traces, checks or result object), "
              f"alternated {p['rounds']} times in one process: ddmr {p['ddmr_median_s'] * 1e3:.2f} "
              f"ms, peer {p['peer_median_s'] * 1e3:.2f} ms, **ratio {p['ratio']:.3f}** "
              f"(target ≤ 0.95). The pure-Python loop of the same equations takes "
              f"{q['peer_median_s'] * 1e3:.0f} ms: {q['ratio']:.0f}× slower.", ""]
    m = r["long_run_memory"]
    lines += [f"A {m['t_final_s']:g} s `thesis-circle` run (`ddmr run --no-figures`, its own "
              f"process, peak resident memory): full traces {m['full']['max_rss_kb'] / 1024:.0f} "
              f"MiB, every 10th sample (`--every 10`) {m['every_10']['max_rss_kb'] / 1024:.0f} MiB "
              f"(**{m['ratio_every_10_to_full']:.3f}** of full). Most of what is left is the "
              f"interpreter, numba and the libraries (a 10 s run peaks at about 220 MiB).", ""]
    return lines


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run through benchmarks/run_all.py")
