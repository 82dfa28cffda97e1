"""The runs of thesis chapter 5 and the baseline inner laws, simulated and measured.

``RUNS`` names every built-in scenario (with its ``--set`` overrides) a figure or a claim
needs; ``run_experiments`` simulates them into ``Runs`` (results and ``compute_metrics`` of
each), then adds ``BASELINE_INNER`` under the thesis outer law on ``BASELINE_SCENARIOS``.
``NOTES`` explains the choices for the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from ddmr.analysis.metrics import compute_metrics
from ddmr.config import Scenario, load_scenario, scenario_to_dict
from ddmr.config.registry import controller_config
from ddmr.sim import SimResult, simulate

__all__ = ["RUNS", "NOTES", "Runs", "run_experiments", "POS_BAND_M", "HEAD_BAND_RAD",
           "THESIS_DISTANCE_M", "SATURATION_NM", "BASELINE_INNER", "BASELINE_SCENARIOS",
           "baseline_key", "run_baselines", "with_baseline_controller", "OPEN_LOOP_RUNS",
           "DEFAULT_GUARD_FLOOR"]

POS_BAND_M = 0.01  # [m] "on the trajectory" band, the metrics' default
HEAD_BAND_RAD = 0.01  # [rad]
THESIS_DISTANCE_M = 72.0  # [m] Fig 5.4 text
SATURATION_NM = 150.0  # [N m] the thesis's "about 150 N m", used as an actuator limit
DEFAULT_GUARD_FLOOR = 1e-4  # [rad] the scenarios' guard floor (CascadeController.guard_floor)
OPEN_LOOP_RUNS = ("forward", "backward", "ccw", "cw")  # no controller: no guard floor

# key -> (built-in scenario, --set overrides, what it is for)
RUNS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "forward": ("open-loop-forward", (), "Figs 5.2-5.4: +0.78 N m on both wheels"),
    "backward": ("open-loop-backward", (), "Fig 5.5: −0.78 N m on both wheels"),
    "ccw": ("open-loop-ccw", (), "Fig 5.6: 0.78 N m on the right wheel only"),
    "cw": ("open-loop-cw", (), "Fig 5.7: 0.78 N m on the left wheel only"),
    "circle_2_1_30": ("thesis-circle-from-2-1-30deg", (),
                      "Figs 5.9, 5.10, 5.12, 5.13, 5.11 overlay: start (2, 1, π/6), Ω = 1"),
    "circle_origin": ("thesis-circle", (), "Fig 5.11: start (0, 0, 0) per its caption, Ω = 1"),
    "circle_1_0_60": ("thesis-circle-from-1-0-60deg", (), "Figs 5.14, 5.15: start (1, 0, π/3)"),
    "circle_1_1": ("thesis-circle-from-1-1-0", (), "Fig 5.16: start (1, 1, 0)"),
    "circle_omega2": ("thesis-circle-omega2", (), "Fig 5.10 claim: Ω = 2 from (0, 0, 0)"),
    "disturbed": ("thesis-disturbed", (), "Figs 5.17-5.22: Table 5.4 disturbances, (0, 0, 0)"),
    "matched_only": ("thesis-disturbed", ("name=thesis-disturbed-matched-only",
                                          "disturbance.external.variance=0.0"),
                     "matched sin(20 t) only"),
    "undisturbed": ("thesis-disturbed", ("name=thesis-disturbed-off",
                                         "disturbance.external.variance=0.0",
                                         "disturbance.matched.amplitude=0.0"),
                    "the disturbed run's setting with both disturbances off"),
    "literal_2_1_30": ("thesis-circle-from-2-1-30deg",
                       ("name=thesis-literal-from-2-1-30deg",
                        "controller.inner.variant=thesis-literal"),
                       "eq 4.29 as printed, start (2, 1, π/6)"),
    "literal_origin": ("thesis-circle", ("name=thesis-literal-circle",
                                         "controller.inner.variant=thesis-literal"),
                       "eq 4.29 as printed, start (0, 0, 0)"),
    "saturated_origin": ("thesis-circle", ("name=thesis-circle-sat150",
                                           f"controller.torque_limit={SATURATION_NM}"),
                         "torque limit 150 N m, start (0, 0, 0)"),
    "saturated_disturbed": ("thesis-disturbed", ("name=thesis-disturbed-sat150",
                                                 f"controller.torque_limit={SATURATION_NM}"),
                            "torque limit 150 N m, disturbed"),
}

NOTES = (
    "Starting poses. The thesis text states (2 m, 1 m, π/6) before Fig 5.9, (1, 0, π/3) before "
    "Fig 5.14, and the captions of Figs 5.11 and 5.16 say (0, 0) and (1 m, 1 m). We run Figs "
    "5.9, 5.10, 5.12 and 5.13 from (2, 1, π/6) as the text says; Fig 5.11 from (0, 0, 0) as its "
    "caption says, with the (2, 1, π/6) run overlaid; Figs 5.14-5.15 from (1, 0, π/3); Fig 5.16 "
    "from (1, 1, 0). Section 5.3 gives no start for the disturbed run (Figs 5.17-5.22); we use "
    "(0, 0, 0), the built-in 'thesis-disturbed'. (2, 1) is the reference point at t = 0, so from "
    "(2, 1, π/6) the robot starts on the trajectory with only a heading error of π/3.",
    "Reference. Table 5.2 writes x_d = 1 + cos t, y_d = 1 + sin t (Ω = 1 rad/s, so v_d = 1 m/s, "
    "ω_d = 1 rad/s) but also v_r = ω_r = 2. All figures use Ω = 1 as written; a run at Ω = 2 "
    "checks the Fig 5.10 claim of 2 m/s and 2 rad/s.",
    "Simulation. Sampled-data controller at T = 1 ms with zero-order hold, plant by RK4 with 4 "
    "substeps, thesis gains of Table 5.3, the corrected equations listed under Errata. The "
    "external torque is N(0, 10 (N m)²), held 0.1 s, seed 0, on from 3 s (right) and 5 s (left) "
    "and left on to the end (Table 5.4 gives no end); the two wheels draw independent streams "
    "spawned from seed 0 (ddmr.disturbances), where Simulink's 'seed = 0' on both would make them "
    "identical.",
    "Bands. 'On the trajectory' means position error ≤ 1 cm and heading error ≤ 0.01 rad, "
    "entered and kept to the end of the run (or of the window considered).",
)

# The thesis claims its inner GFTSMC-QR improves convergence speed, precision and chattering over
# earlier sliding-mode designs but compares against none. These inner laws run under the same
# outer law (eq 4.18), on the same scenarios and seeds, with their documented defaults
# (docs/controllers.md), so the comparison isolates the inner loop the thesis proposes.
BASELINE_INNER: dict[str, str] = {
    "smc-sign": "classical SMC, sign",
    "smc": "classical SMC, boundary layer",
    "tsmc": "terminal SMC",
    "ntsmc": "non-singular terminal SMC",
    "gft-exp": "GFT surface + exponential reaching law",
}
BASELINE_SCENARIOS = ("circle_origin", "circle_2_1_30", "circle_1_0_60", "circle_1_1",
                      "disturbed")


@dataclass
class Runs:
    """The results and metrics of every run in ``RUNS``, with the choices they were made and
    measured with: the position band [m] and heading band [rad] ("on the trajectory"), and the
    guard floor [rad] of every closed-loop run."""

    results: dict[str, SimResult]
    metrics: dict[str, dict[str, Any]]
    pos_band: float = POS_BAND_M
    head_band: float = HEAD_BAND_RAD
    guard_floor: float = DEFAULT_GUARD_FLOOR

    def __getitem__(self, key: str) -> SimResult:
        return self.results[key]

    def m(self, key: str, name: str) -> Any:
        return self.metrics[key][name]

    def remeasured(self, pos_band: float) -> Runs:
        """The same results measured with position band ``pos_band`` [m] (no simulation)."""
        out = replace(self, results=dict(self.results), metrics={}, pos_band=pos_band)
        for key, result in self.results.items():
            _measure(out, key, result)
        return out


def _measure(runs: Runs, key: str, result: SimResult) -> None:
    runs.results[key] = result
    runs.metrics[key] = compute_metrics(result, pos_tol=runs.pos_band, head_tol=runs.head_band)


def _overrides(key: str, guard_floor: float) -> tuple[str, ...]:
    """Run ``key``'s overrides, with the guard floor when it is not the scenarios' own."""
    extra = () if key in OPEN_LOOP_RUNS or guard_floor == DEFAULT_GUARD_FLOOR else (
        f"controller.guard_floor={guard_floor!r}",)
    return RUNS[key][1] + extra


def run_experiments(keys: tuple[str, ...] | None = None, *,
                    guard_floor: float = DEFAULT_GUARD_FLOOR,
                    baselines: bool | None = None, progress: Any = None) -> Runs:
    """Simulate the runs of ``RUNS`` (all by default) with ``guard_floor`` [rad] in every
    closed-loop run, then the baselines of ``BASELINE_INNER`` on ``BASELINE_SCENARIOS``
    (``baselines``; default: when all runs are simulated), and measure each;
    ``progress(phase, done, total)`` after each run (``ddmr.studies.progress``)."""
    runs = Runs({}, {}, guard_floor=guard_floor)
    keys_run = keys or tuple(RUNS)
    with_baselines = keys is None if baselines is None else baselines
    total = len(keys_run) + (len(BASELINE_SCENARIOS) * len(BASELINE_INNER)
                             if with_baselines else 0)
    report = _counter("simulating the experiments", total, progress)
    for key in keys_run:
        _measure(runs, key, simulate(load_scenario(RUNS[key][0], _overrides(key, guard_floor))))
        report()
    if with_baselines:
        run_baselines(runs, report)
    return runs


def _counter(phase: str, total: int, progress: Any):
    """A function that reports one more of ``total`` items done to ``progress`` (if any)."""
    done = 0

    def advance() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(phase, done, total)

    if progress is not None:
        progress(phase, 0, total)
    return advance


def baseline_key(scenario_key: str, inner: str) -> str:
    """Key in ``Runs`` of baseline ``inner`` on the scenario of run ``scenario_key``."""
    return f"{scenario_key}|{inner}"


def with_baseline_controller(scenario: Scenario, name: str) -> Scenario:
    """``scenario`` with its ``[controller]`` replaced by registered controller ``name`` at its
    default gains, keeping the scenario's ``guard_floor``, ``torque_limit`` (when finite) and
    ``model`` (when set)."""
    old = scenario.controller
    options: dict[str, Any] = {"guard_floor": old.guard_floor}
    limit = getattr(old, "torque_limit", math.inf)
    if math.isfinite(limit):
        options["torque_limit"] = limit
    if getattr(old, "model", None) is not None:
        options["model"] = old.model
    controller = controller_config(name, **options)
    return Scenario.model_validate({
        **scenario_to_dict(scenario),
        "controller": controller.model_dump(mode="python", exclude_none=True)})


def run_baselines(runs: Runs, on_run: Any = None) -> None:
    """Add the ``BASELINE_INNER`` laws on the ``BASELINE_SCENARIOS`` runs' scenarios to ``runs``
    (``on_run()`` after each)."""
    for key in BASELINE_SCENARIOS:
        base = runs[key].scenario
        for inner in BASELINE_INNER:
            scenario = with_baseline_controller(base, f"thesis-gftsm+{inner}")
            _measure(runs, baseline_key(key, inner), simulate(scenario))
            if on_run is not None:
                on_run()
