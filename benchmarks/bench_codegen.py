"""The numbers of docs/codegen.md: the C controller in closed loop on the ddmr plant against
the simulator (double and float), and the float build on the emulated Cortex-M4F: its sizes,
whether the board's outputs are the host float build's bits, and the instructions per step.

    python benchmarks/bench_codegen.py [--quick]

Needs gcc; the target part needs gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm
and valgrind (skipped, and said so, without them).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

LOOPS = (("thesis", "thesis-circle"), ("thesis", "thesis-circle-omega2"),
         ("thesis", "thesis-circle-from-2-1-30deg"), ("gftsm-any", "thesis-circle"),
         ("kanayama+pid", "thesis-circle"), ("smc+smc", "thesis-circle"))
TARGETS = tuple((name, "thesis-circle") for name in
                ("thesis", "gftsm-any", "smc+tsmc", "kanayama+pid", "fierro-lewis")) + (
    ("thesis", "pioneer-3dx-circle"), ("thesis", "thesis-circle-encoders"))


def closed_loops(work: Path) -> dict:
    from ddmr.codegen.emit import generate
    from ddmr.codegen.host import HostController, closed_loop
    from ddmr.codegen.library import scenario_for
    from ddmr.sim.inputs import build_inputs
    from ddmr.sim.simulate import simulate

    out = {}
    for name, scenario in LOOPS:
        sc = scenario_for(name, scenario)
        res, inputs = simulate(sc, record=1), build_inputs(sc)
        row = {}
        for precision in ("double", "float"):
            controller = HostController(generate(sc, precision),
                                        work / f"{name}-{scenario}-{precision}")
            d = closed_loop(controller, inputs, len(res.t) - 1) - res.states
            row[precision] = {"position_m": float(np.hypot(d[:, 0], d[:, 1]).max()),
                              "heading_rad": float(np.abs(d[:, 2]).max())}
        out[f"{name} @ {scenario}"] = row
    return out


def on_target(work: Path, n_steps: int) -> dict:
    from ddmr.codegen import target
    from ddmr.codegen.emit import generate
    from ddmr.codegen.library import scenario_for

    if target.tools_missing():
        return {"skipped": f"missing {', '.join(target.tools_missing())}"}
    out = {}
    for name, scenario in TARGETS:
        sc = scenario_for(name, scenario)
        sc = sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": n_steps * 1e-3})})
        rows, refs, counts = target.recorded_inputs(sc, n_steps)
        generated = generate(sc, "float")
        d = work / f"pil-{name}-{scenario}".replace("+", "_")
        fw = target.build_firmware(generated, d, rows, refs, counts)
        board = target.run_firmware(fw).splitlines()
        host = target.build_host_replay(generated, d / "host", rows, refs, counts).splitlines()
        counted = target.count_step_instructions(fw, d)
        out[f"{name} @ {scenario}"] = {
            "library": fw.library_sizes, "libm": list(fw.libm_functions),
            "soft_double": list(fw.soft_double), "fused": list(fw.fused),
            "steps_bit_equal": sum(b == h for b, h in zip(board, host)), "steps": len(board),
            "instructions": {"first": counted[0], "mean": float(np.mean(counted)),
                             "max": max(counted)},
            "host_callgrind": target.host_step_instructions(d / "host", n_steps)}
    return out


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    with tempfile.TemporaryDirectory() as tmp:
        result = {"closed_loop": {} if quick else closed_loops(Path(tmp)),
                  "target": on_target(Path(tmp), 100 if quick else 1000)}
    print(json.dumps(result, indent=2))
