"""Record the diverged golden cases under the divergence rule of ddmr 0.3.

    python tests/golden/record_divergence.py         # rewrites tests/golden/divergence.json

``results.json`` holds what the code before the law-interface refactor computed. Since 0.3 the
divergence check names the cause first: it checks the inputs (external torques), then the
applied torques (non-finite, or beyond ``TORQUE_LIMIT`` = 1e6 N m), then the states, then the
report channels (``ddmr.kernel.checks``). A run that never diverged is unaffected and stays
checked against ``results.json``; a run that diverged may now stop a few samples earlier, on the
torque that drove the state away. This script records those runs, on the current code, in the
format of ``results.json``; ``tests/test_golden.py`` checks them against this file and checks
that each stops no later than it did before. When this file was written, each new trace was
also checked to be a prefix, bit for bit, of the trace the earlier code computed (the states
and torques up to the new stop are unchanged; only where the run stops moved).

Do not rerun it to make a failing test pass: a difference means a result changed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from golden.record_results import encode, run_record  # noqa: E402

OUT = HERE / "divergence.json"


def main() -> None:
    import ddmr
    from test_golden import CASES, scenario_of

    cases = {}
    for case, want in sorted(CASES.items()):
        if want["divergence"] is None:
            continue
        cases[case] = run_record(scenario_of(case))
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=HERE, capture_output=True,
                            text=True, check=False).stdout.strip() or None
    data = {"recorded_at_commit": commit, "ddmr_version": ddmr.__version__,
            "cases": encode(cases)}
    OUT.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {OUT}: {len(cases)} runs", file=sys.stderr)


if __name__ == "__main__":
    main()
