"""Fast mode against the exact loop, for every built-in controller pairing: throughput of the
same 10 s runs of `thesis-disturbed` in one process, serial (one thread), after a warm-up that
compiles both loops."""

from __future__ import annotations

import numpy as np

from common import timed

TARGET = 2.5  # fast / exact


def run(repeats: int, quick: bool) -> dict:
    from ddmr import available_controllers, controller_config, load_scenario, simulate_batch
    from ddmr.config.registry import ALIASES

    base = load_scenario("thesis-disturbed", ["sim.t_final=2.0"] if quick else [])
    n = 64 if quick else 128
    names = [c for c in available_controllers() if c not in ALIASES]
    if quick:
        names = names[:3]
    out = {}
    for name in names:
        sc = base.model_copy(update={"controller": controller_config(name)})
        variations = [{"initial.x": 0.01 * i, "seed": i} for i in range(n)]
        exact = timed(lambda: simulate_batch(sc, variations, workers=1), repeats)
        fast = timed(lambda: simulate_batch(sc, variations, mode="fast", workers=1), repeats)
        e = simulate_batch(sc, variations, workers=1)
        f = simulate_batch(sc, variations, mode="fast", workers=1)
        out[name] = {"runs": n, "exact_runs_per_s": n / exact["median_s"],
                     "fast_runs_per_s": n / fast["median_s"],
                     "ratio": exact["median_s"] / fast["median_s"],
                     "bit_equal": bool(np.array_equal(e.metrics, f.metrics, equal_nan=True)),
                     "lane_runs": int(f.lane_runs), "repeats": repeats}
    if not quick:
        add_profiles(out)
    return out


def add_profiles(out: dict) -> None:
    """A perf profile (profile_laws.py) of each pairing below the target, in both modes."""
    from profile_laws import profile

    for name, v in out.items():
        if v["ratio"] < TARGET:
            v["profile"] = {mode: profile(name, mode) for mode in ("exact", "fast")}


def render(r: dict) -> list[str]:
    ratios = [v["ratio"] for v in r.values()]
    lines = ["## Fast mode for every controller", "",
             f"Serial throughput (one thread) of {next(iter(r.values()))['runs']} ten-second "
             f"`thesis-disturbed` runs per pairing, exact loop against fast mode, medians of "
             f"{next(iter(r.values()))['repeats']} timings each; `bit_equal`: every metric of "
             f"every run identical in both modes. Ratio over the {len(r)} pairings: "
             f"{min(ratios):.2f}–{max(ratios):.2f}× (median {np.median(ratios):.2f}×; target "
             f"≥ 2.5×).", "",
             "| controller | exact runs/s | fast runs/s | fast / exact | bit-equal |",
             "|---|---|---|---|---|"]
    for name, v in sorted(r.items(), key=lambda kv: kv[1]["ratio"]):
        lines.append(f"| `{name}` | {v['exact_runs_per_s']:.0f} | {v['fast_runs_per_s']:.0f} | "
                     f"{v['ratio']:.2f}× | {'yes' if v['bit_equal'] else 'NO'} |")
    return lines + [""] + _render_profiles(r)


def _render_profiles(r: dict) -> list[str]:
    slow = {k: v for k, v in r.items() if v["ratio"] < TARGET and v.get("profile")}
    if not slow:
        return []
    lines = [f"### Pairings below {TARGET}×: where their time goes", "",
             "`perf record` of 1,024 runs in each mode (`benchmarks/profile_laws.py`), user-space "
             "samples by shared object: **libm** holds the scalar calls (one per lane and value "
             "even in fast mode, where the vectoriser splits the vector back into lanes around "
             "each call), **libmvec** the vector calls, the rest is the compiled loop.", "",
             "| pairing | mode | libm | libmvec | rest | top libm functions (share of all samples) |",
             "|---|---|---|---|---|---|"]
    for name, v in sorted(slow.items()):
        for mode, p in v["profile"].items():
            if p is None:
                continue
            top = ", ".join(f"{f.split('@')[0]} {x:.0f} %" for f, x in p["libm_functions"].items())
            lines.append(f"| `{name}` | {mode} | {p['libm']:.0%} | {p['libmvec']:.0%} | "
                         f"{p['rest']:.0%} | {top} |")
    lines += ["", "These laws (the GFT surface of `gftsm-any` and of `gft-exp`, `ntsmc`'s power, "
              "the arctan of `smc` and `gftsm-any`) evaluate their exps, powers and arctan with "
              "libm, because their results were recorded with libm before fast mode existed and "
              "must stay bit for bit what they were (`tests/test_golden.py`). libm has no vector "
              "variant, so in fast mode those calls still run once per lane: in the profile above "
              "they take about the same absolute time in both modes, and they are a larger share "
              "of the fast loop's time than of the exact loop's. Moving these laws to libmvec, as "
              "the thesis laws are, would lift them to the others' ratios, at the price of "
              "changing their results in the last bits; ddmr keeps the results.", ""]
    return lines
