"""Record the golden results that ``tests/test_golden.py`` holds every later version to.

    python tests/golden/record_results.py            # rewrites tests/golden/results.json

It was run once, on the commit before the law-interface refactor (the commit is stored in the
file; to rerun it there, check that commit out beside this one and run this script with its
``src`` first on PYTHONPATH), so that the refactor and every later change that claims "results unchanged" is checked
bit for bit against what the earlier code computed: for every built-in scenario and for every
outer × inner controller pairing on six scenarios, the number of samples, the divergence, the
final state, a SHA-256 digest of the state and torque traces, and every metric of
``compute_metrics``; for two batches, every metric in exact and fast mode. Floats are stored
with ``float.hex`` so that equality is exact.

Do not rerun it to make a failing test pass: a difference means a result changed.
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "results.json"

# (case suffix, base scenario, overrides) run with every controller pairing; the "line" case
# also replaces the reference by LINE_REFERENCE
PAIRING_SCENARIOS = (
    ("circle", "thesis-circle", ()),
    ("disturbed", "thesis-disturbed", ()),
    ("clockwise", "thesis-circle", ("reference.omega=-1.0",)),
    ("limited", "thesis-circle", ("controller.torque_limit=20.0",)),
    ("mismatch", "thesis-disturbed", ("controller.model.m_c=7.2",
                                      "controller.guard_floor=0.001")),
    ("line", "thesis-circle", ("initial.y=0.3",)),
)
LINE_REFERENCE = {"type": "line", "x0": 0.0, "y0": 0.0, "heading": 0.0, "speed": 0.5}
BATCH_CASES = (
    ("batch-thesis-disturbed", "thesis-disturbed", "thesis"),
    ("batch-kanayama-pid", "thesis-disturbed", "kanayama+pid"),
)
N_BATCH = 70


def encode(value):
    """JSON-safe, exact: floats as hex strings, containers recursively."""
    if isinstance(value, dict):
        return {str(k): encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value).hex()
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return encode(value.tolist())
    return value


def trace_digest(result) -> str:
    """SHA-256 of the time, state and torque traces, every NaN written as the same NaN (a
    NaN's sign and payload bits carry no meaning and differ between instruction sequences)."""
    h = hashlib.sha256()
    for arr in (result.t, result.states, result.tau, result.tau_ext):
        values = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(np.where(np.isnan(values), np.nan, values).tobytes())
    return h.hexdigest()


def run_record(scenario) -> dict:
    import ddmr

    result = ddmr.simulate(scenario)
    div = result.divergence
    return {
        "rows": int(result.t.shape[0]),
        "divergence": None if div is None else {"signal": div.signal, "time": div.time,
                                                "value": div.value},
        "final_state": result.final_state(),
        "trace_digest": trace_digest(result),
        "metrics": ddmr.compute_metrics(result),
    }


def with_controller(scenario, name: str, overrides, reference=None):
    import ddmr
    from ddmr.scenarios import scenario_to_dict

    data = scenario_to_dict(scenario)
    if reference is not None:
        data["reference"] = dict(reference)
    data["controller"] = ddmr.controller_config(name).model_dump(mode="python",
                                                                  exclude_none=True)
    base = ddmr.Scenario.model_validate(data)
    return ddmr.load_scenario(base, list(overrides)) if overrides else base


def pairing_names() -> list[str]:
    from ddmr.control.registry import INNER_NAMES, OUTER_NAMES

    return [f"{o}+{i}" for o in OUTER_NAMES for i in INNER_NAMES]


def batch_variations() -> list[dict]:
    rng = np.random.default_rng(12345)
    return [{"initial.x": float(rng.uniform(-1, 1)), "initial.y": float(rng.uniform(-1, 1)),
             "seed": int(k)} for k in range(N_BATCH)]


def main() -> None:
    import ddmr

    cases: dict[str, dict] = {}
    for name in ddmr.builtin_names():
        cases[f"builtin/{name}"] = run_record(ddmr.load_scenario(name))
    for suffix, base_name, overrides in PAIRING_SCENARIOS:
        base = ddmr.load_scenario(base_name)
        for pairing in pairing_names():
            ref = LINE_REFERENCE if suffix == "line" else None
            cases[f"{pairing}/{suffix}"] = run_record(with_controller(base, pairing, overrides,
                                                                      ref))
    batches: dict[str, dict] = {}
    for case, base_name, controller in BATCH_CASES:
        sc = with_controller(ddmr.load_scenario(base_name), controller, ())
        entry = {}
        for mode in ("exact", "fast"):
            res = ddmr.simulate_batch(sc, batch_variations(), mode=mode, workers=1)
            entry[mode] = {"metric_names": list(res.metric_names),
                           "metrics": res.metrics, "rows": res.rows,
                           "bad_signal": res.bad_signal}
        batches[case] = entry
    try:
        # the commit of the ddmr that computed the results (not of this script's checkout)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(ddmr.__file__).parent,
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = None
    data = {"recorded_at_commit": commit, "ddmr_version": ddmr.__version__,
            "pairing_scenarios": [list(map(str, (s, b, list(o)))) for s, b, o in PAIRING_SCENARIOS],
            "n_batch": N_BATCH, "cases": encode(cases), "batches": encode(batches)}
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {OUT}: {len(cases)} runs, {len(batches)} batches", file=sys.stderr)


if __name__ == "__main__":
    main()
