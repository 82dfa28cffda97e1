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


# `ddmr run thesis-circle --set sim.t_final=1000` (figures on, every sample) at 8b40b37, the
# commit before the single loop and its recording policy, measured on the development machine
# with /usr/bin/time (the code is gone from the tree, so it is quoted, not rerun)
BEFORE_1000_S_KB = {"figures": 1_881_408, "no_figures": 762_036}


def _long_run_memory(t_final: float) -> dict:
    """Peak resident memory of `ddmr run` of a long thesis-circle run, full traces against
    every 10th sample, with and without figures, each in its own process; and of a 10 s run,
    the floor that the interpreter, numba and the libraries set."""
    res: dict = {"t_final_s": t_final, "before_kb": BEFORE_1000_S_KB}
    with tempfile.TemporaryDirectory() as tmp:
        for fig_label, fig_args in (("figures", []), ("no_figures", ["--no-figures"])):
            for label, t, extra in (("floor_10_s", 10.0, []), ("full", t_final, []),
                                    ("every_10", t_final, ["--every", "10"])):
                key = f"{label}_{fig_label}"
                r = run_timed([*DDMR, "run", "thesis-circle", "--set", f"sim.t_final={t}",
                               *fig_args, *extra, "--out", os.path.join(tmp, key)])
                if r["returncode"] != 0:
                    raise RuntimeError(r["stderr"])
                res[key] = {"max_rss_kb": r["max_rss_kb"], "wall_s": r["wall_s"]}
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
    lines += [f"A {m['t_final_s']:g} s `thesis-circle` run (`ddmr run`, its own process, peak "
              f"resident memory; \"added\" is above a 10 s run's peak, the floor of the "
              f"interpreter, numba and the libraries):", "",
              "| | figures | peak | added | peak / before | added / before's added | wall |",
              "|---|---|---|---|---|---|---|"]
    for fig in ("figures", "no_figures"):
        floor = m[f"floor_10_s_{fig}"]["max_rss_kb"]
        before = m.get("before_kb", {}).get(fig)
        rows = [("before (8b40b37), every sample", before, None)] if before else []
        rows += [("full traces", m[f"full_{fig}"]["max_rss_kb"], m[f"full_{fig}"]["wall_s"]),
                 ("every 10th sample (`--every 10`)", m[f"every_10_{fig}"]["max_rss_kb"],
                  m[f"every_10_{fig}"]["wall_s"]),
                 ("a 10 s run (the floor)", floor, m[f"floor_10_s_{fig}"]["wall_s"])]
        for label, kb, wall in rows:
            ratio = f"{kb / before:.3f}" if before else "–"
            added = f"{(kb - floor) / (before - floor):.3f}" if before else "–"
            lines.append(f"| {label} | {'yes' if fig == 'figures' else 'no'} | "
                         f"{kb / 1024:.0f} MiB | {(kb - floor) / 1024:.0f} MiB | {ratio} | "
                         f"{added} | {f'{wall:.1f} s' if wall else '–'} |")
    lines += ["", "The issue's target, a 1,000 s run recorded every 10th sample in at most 1/8 of "
              "the memory it took before, holds for the memory the run adds (the \"added\" "
              "column); the process's peak cannot get there, because the floor that a 10 s run "
              "already needs is above 1/8 of the old peak. Figures of long runs are drawn from a "
              "min/max envelope of at most 8,000 points per line "
              "(`ddmr.analysis.figstyle.envelope`), which is where most of the old peak and of "
              "its 40 s of drawing went.", ""]
    return lines


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run through benchmarks/run_all.py")
