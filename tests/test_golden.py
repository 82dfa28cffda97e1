"""Every result is what the code before the law-interface refactor computed, bit for bit.

``tests/golden/results.json`` was written by ``tests/golden/record_results.py`` on the commit
it names. Runs that diverged are held to ``divergence.json`` instead
(``tests/golden/record_divergence.py``: since 0.3 the divergence check names the torque that
drove a run away, so such a run may stop a few samples earlier). For every built-in scenario, and for every outer × inner pairing on six scenarios,
this test reruns the case and compares the number of samples, the divergence, the final state,
a digest of the state and torque traces and every metric of ``compute_metrics`` exactly; for
two batches it compares every metric in exact and fast mode.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

import ddmr
from ddmr.config.loader import scenario_to_dict

GOLDEN = json.loads((Path(__file__).parent / "golden" / "results.json").read_text())
CASES = GOLDEN["cases"]
# diverged cases under the 0.3 divergence rule (torques checked before states, 1e6 N m bound):
# written by tests/golden/record_divergence.py; every other case is held to results.json
_DIVERGENCE_FILE = Path(__file__).parent / "golden" / "divergence.json"
REDIVERGED = (json.loads(_DIVERGENCE_FILE.read_text())["cases"]
              if _DIVERGENCE_FILE.exists() else {})
SCENARIOS = {suffix: (base, overrides) for suffix, base, overrides in
             ((s, b, eval(o)) for s, b, o in GOLDEN["pairing_scenarios"])}  # noqa: S307
LINE_REFERENCE = {"type": "line", "x0": 0.0, "y0": 0.0, "heading": 0.0, "speed": 0.5}


def decode(value):
    """The inverse of the recorder's ``encode`` for floats stored as hex strings."""
    if isinstance(value, dict):
        return {k: decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode(v) for v in value]
    if isinstance(value, str):
        try:
            return float.fromhex(value)
        except ValueError:
            return value
    return value


def trace_digest(result) -> str:
    """SHA-256 of the time, state and torque traces, every NaN written as the same NaN (a
    NaN's sign and payload bits carry no meaning and differ between instruction sequences)."""
    h = hashlib.sha256()
    for arr in (result.t, result.states, result.tau, result.tau_ext):
        values = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(np.where(np.isnan(values), np.nan, values).tobytes())
    return h.hexdigest()


def with_controller(scenario, name, overrides, reference=None):
    data = scenario_to_dict(scenario)
    if reference is not None:
        data["reference"] = dict(reference)
    data["controller"] = ddmr.controller_config(name).model_dump(mode="python",
                                                                 exclude_none=True)
    base = ddmr.Scenario.model_validate(data)
    return ddmr.load_scenario(base, list(overrides)) if overrides else base


def scenario_of(case: str):
    head, suffix = case.split("/")
    if head == "builtin":
        return ddmr.load_scenario(suffix)
    base, overrides = SCENARIOS[suffix]
    ref = LINE_REFERENCE if suffix == "line" else None
    return with_controller(ddmr.load_scenario(base), head, overrides, ref)


def same(got, want, path=""):
    """Exact equality of nested metric dicts (floats bitwise, NaN never stored: None)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) >= set(want), f"{path}: keys {set(want) - set(got or {})}"
        for k in want:
            same(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, float):
        assert isinstance(got, float), f"{path}: {got!r} is not a float"
        assert got == want or (math.isnan(got) and math.isnan(want)), f"{path}: {got!r} != {want!r}"
    else:
        assert got == want, f"{path}: {got!r} != {want!r}"


@pytest.mark.parametrize("case", sorted(CASES))
def test_result_unchanged(case):
    want = CASES[case]
    if want["divergence"] is not None:
        assert case in REDIVERGED, f"{case}: diverged, and not in divergence.json"
        assert REDIVERGED[case]["rows"] <= want["rows"]  # the new rule stops no later
        want = REDIVERGED[case]
    result = ddmr.simulate(scenario_of(case))
    assert result.samples == want["rows"]
    div = want["divergence"]
    if div is None:
        assert result.divergence is None
    else:
        assert result.divergence is not None
        assert result.divergence.signal == div["signal"]
        assert result.divergence.time == float.fromhex(div["time"])
        want_value = float.fromhex(div["value"])
        assert result.divergence.value == want_value or (np.isnan(want_value)
                                                           and np.isnan(result.divergence.value))
    same(result.final_state(), decode(want["final_state"]))
    assert trace_digest(result) == want["trace_digest"]
    same(ddmr.compute_metrics(result), decode(want["metrics"]))


@pytest.mark.parametrize("case", sorted(GOLDEN["batches"]))
@pytest.mark.parametrize("mode", ["exact", "fast"])
def test_batch_unchanged(case, mode):
    want = GOLDEN["batches"][case][mode]
    base, controller = {"batch-thesis-disturbed": ("thesis-disturbed", "thesis"),
                        "batch-kanayama-pid": ("thesis-disturbed", "kanayama+pid")}[case]
    sc = with_controller(ddmr.load_scenario(base), controller, ())
    rng = np.random.default_rng(12345)
    variations = [{"initial.x": float(rng.uniform(-1, 1)), "initial.y": float(rng.uniform(-1, 1)),
                   "seed": int(k)} for k in range(GOLDEN["n_batch"])]
    res = ddmr.simulate_batch(sc, variations, mode=mode, workers=1)
    assert list(res.metric_names) == want["metric_names"]
    got = res.metrics
    expect = np.array(decode(want["metrics"]), dtype=float)
    np.testing.assert_array_equal(got, expect)
    np.testing.assert_array_equal(res.rows, want["rows"])
    np.testing.assert_array_equal(res.bad_signal, want["bad_signal"])
    if mode == "fast":
        assert res.lane_runs == GOLDEN["n_batch"]
