"""`ddmr codegen`: the translator on single kernel functions, the generated library's shape
(deterministic, C99 with only three headers, no mutable globals, warning-free), every built-in
pairing generated within the time budget, the command's errors, and bit-equality with the
simulator when both use libm (docs/codegen.md)."""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ddmr.codegen.emit import generate
from ddmr.codegen.library import scenario_for
from ddmr.codegen.standalone import standalone
from ddmr.codegen.values import CodegenError
from ddmr.config import load_scenario, registry
from ddmr.kernel import mvec, reaching, surfaces
from ddmr.kernel.cascade import open_loop_torque

ROOT = Path(__file__).resolve().parents[1]
GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2"]


def _compile(source: str, tmp_path: Path, name: str = "f") -> ctypes.CDLL:
    c = tmp_path / f"{name}.c"
    c.write_text(source)
    lib = tmp_path / f"lib{name}.so"
    subprocess.run([GCC, *FLAGS, "-fPIC", "-shared", "-o", str(lib), str(c), "-lm"],
                   check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


def _call(lib, args, n_out: int) -> list[float]:
    out = (ctypes.c_double * n_out)()
    cargs = []
    for a in args:
        if isinstance(a, tuple):
            cargs.append((ctypes.c_double * len(a))(*a))
        else:
            cargs.append(ctypes.c_double(a))
    lib.f(*cargs, out)
    return list(out)


@needs_gcc
def test_sign_and_saturation_translate_with_their_branches(tmp_path):
    lib = _compile(standalone(surfaces.sign, (None,)), tmp_path, "sign")
    lib.f = lib.f
    assert [_call(lib, (x,), 1)[0] for x in (-2.5, 0.0, 3.0, math.nan)] == [-1.0, 0.0, 1.0, 0.0]
    lib2 = _compile(standalone(surfaces.saturation, (None, None)), tmp_path, "sat")
    assert [_call(lib2, (x, 0.5), 1)[0] for x in (-2.0, 0.25, 9.0)] == [-1.0, 0.5, 1.0]
    assert _call(lib2, (-3.0, 0.0), 1)[0] == -1.0  # width 0: sign


@needs_gcc
def test_gft_surface_and_reaching_law_equal_the_kernel(tmp_path):
    sp = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
    lib = _compile(standalone(surfaces.gft_and_derivative_libm, (None, 6, None, None)),
                   tmp_path, "gft")
    power = surfaces.guard_power(0.6, 1e-4)
    for x in (-2.0, -0.3, 0.0, 5e-5, 0.7, 3.0):
        value, slope, guarded = surfaces.gft_and_derivative_libm(x, sp, 1e-4, power)
        assert _call(lib, (x, sp, 1e-4, power), 3) == [value, slope, float(guarded)]
    rp = (2.0, 3.0, 0.5, 1.3, 0.5, 600.0, 400.0, 10.0, 0.5)
    lib = _compile(standalone(reaching.reaching_terms, (None, None, None, 9),
                              constants={0: mvec.PACKED}), tmp_path, "reach")
    for s in (-1.5, -0.02, 0.0, 0.001, 0.9999, 2.0):
        expected = reaching.reaching_terms(mvec.PACKED, s, -s, rp)
        got = _call(lib, (s, -s, rp), 2)
        assert got == pytest.approx(expected, rel=1e-13, abs=0.0)  # libmvec vs libm: ulps


def test_a_loop_is_refused_with_its_place():
    with pytest.raises(CodegenError, match=r"open_loop_torque \(line \d+\): a For statement"):
        standalone(open_loop_torque, (None, None, None))


def test_generation_is_deterministic_and_self_contained():
    sc = load_scenario("thesis-circle")
    first = generate(sc).files
    assert generate(sc).files == first
    assert sorted(first) == ["ddmr_controller.c", "ddmr_controller.h"]
    text = first["ddmr_controller.h"] + first["ddmr_controller.c"]
    assert sorted(set(re.findall(r"#include <([^>]+)>", text))) == ["math.h", "stdbool.h",
                                                                      "stdint.h"]
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text)
    # file-scope objects: only the const constants struct
    c = first["ddmr_controller.c"]
    assert re.findall(r"^static [^(]*?=", c, re.MULTILINE) == [
        "static const ddmr_constants DDMR_CONSTANTS ="]
    assert "600.0,  /* rho */" in c and "23.88643023320984," in c  # gains, prepared constant
    assert "expf" not in c and "expf(" in generate(sc, "float").files["ddmr_controller.c"]


@needs_gcc
def test_every_builtin_pairing_generates_quickly_and_compiles(tmp_path):
    def builtin(name):
        r = registry.resolve(name)
        laws = (registry.outer_law(r.outer), registry.inner_law(r.inner_law))
        return all(law.module.startswith("ddmr.kernel.") for law in laws)

    names = [n for n in registry.available_controllers() if "+" in n and builtin(n)]
    assert len(names) == 48  # 4 outer laws x (9 inner laws + 3 presets)
    scenarios = {n: scenario_for(n, "thesis-circle") for n in names}
    generate(scenarios[names[0]])  # the loop module's imports, once
    start = time.perf_counter()
    generated = {n: generate(sc, p) for n, sc in scenarios.items() for p in ("double",)}
    elapsed = time.perf_counter() - start
    assert elapsed <= 10.0, elapsed
    for name in ("thesis-gftsm+gftsmc-qr", "smc+tsmc", "gftsm-any+pid", "kanayama+ntsmc"):
        for precision in ("double", "float"):
            files = generate(scenarios[name], precision).files
            d = tmp_path / f"{name}-{precision}".replace("+", "_")
            d.mkdir()
            for file, text in files.items():
                (d / file).write_text(text)
            extra = ["-Wdouble-promotion", "-fsingle-precision-constant"] if precision == \
                "float" else []
            subprocess.run([GCC, *FLAGS, *extra, "-c", str(d / "ddmr_controller.c"),
                            "-o", str(d / "x.o")], check=True, capture_output=True)
    assert generated["kanayama+pid"].channels[-3:] == ("tau_r_cmd", "tau_l_cmd", "guard_count")


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, "-m", "ddmr", "codegen", *args], capture_output=True,
                          text=True, env=env, timeout=120, check=False)


def test_cli_writes_the_library_and_refuses_mistakes_in_one_line(tmp_path):
    done = _cli("thesis", "--out", str(tmp_path / "c"))
    assert done.returncode == 0, done.stderr
    assert "reference computed on the board, inputs wheel angles, outputs torques" \
        in done.stdout
    assert (tmp_path / "c" / "ddmr_controller.h").read_text().startswith("/* ddmr_controller.h")
    assert _cli("thesis", "--out", str(tmp_path / "c2")).returncode == 0  # another process
    for name in ("ddmr_controller.h", "ddmr_controller.c"):
        assert (tmp_path / "c2" / name).read_bytes() == (tmp_path / "c" / name).read_bytes()
    done = _cli("thesis", "--scenario", "pioneer-3dx-circle", "--out", str(tmp_path / "p"))
    assert done.returncode == 0 and "outputs torques and motor voltages" in done.stdout
    done = _cli("thesis", "--scenario", "thesis-circle-encoders", "--out", str(tmp_path / "e"))
    assert done.returncode == 0 and "inputs encoder counts" in done.stdout
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for args, message in ((("nope+pid",), "unknown controller 'nope+pid'"),
                          (("thesis", "--precision", "half"), "unknown precision 'half'"),
                          (("thesis", "--scenario", "thesis-circle-ekf"),
                           "does not translate [sensing] with the EKF")):
        done = _cli(*args, "--out", str(tmp_path / "d"))
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and message in done.stderr, done.stderr
    done = _cli("thesis", "--out", str(blocker / "sub"))
    assert done.returncode == 2 and done.stderr.startswith(f"error: --out {blocker / 'sub'}")


_EXACT = """
import sys, numpy as np
from pathlib import Path
from ddmr.codegen.emit import generate
from ddmr.codegen.host import HostController
from ddmr.codegen.library import scenario_for
from ddmr.kernel import mvec
from ddmr.kernel.references import tracking_reference
from ddmr.sim.inputs import build_inputs
from ddmr.sim.simulate import simulate
assert mvec.WIDTH == 1
for name in sys.argv[2:]:
    sc = scenario_for(name, "thesis-circle")
    sc = sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": 1.0})})
    c = HostController(generate(sc), Path(sys.argv[1]) / name.replace("+", "_"))
    res, inp = simulate(sc), build_inputs(sc)
    for k in range(len(res.t)):
        ref = tracking_reference(inp.ref_kind, inp.refp, res.t[k])
        tau_r, tau_l, ch, _, _ = c.step(res.t[k], res.states[k], ref)
        assert np.array_equal(ch, res.reports[k]), (name, k)
        assert (tau_r, tau_l) == tuple(res.tau[k]), (name, k)
print("bit-equal")
"""


@needs_gcc
def test_with_libm_on_both_sides_the_c_is_bit_equal_to_the_simulator(tmp_path):
    """NUMBA_CPU_NAME=generic makes the kernel use libm instead of libmvec (ddmr.kernel.mvec):
    then the translation is exact, every channel and torque to the last bit."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "NUMBA_CPU_NAME": "generic"}
    done = subprocess.run([sys.executable, "-c", _EXACT, str(tmp_path), "thesis-gftsm+gftsmc-qr",
                           "kanayama+tsmc"], capture_output=True, text=True, env=env,
                          timeout=900, check=False)
    assert done.returncode == 0 and done.stdout.strip() == "bit-equal", done.stderr[-3000:]
