"""The float build's own elementary functions (ddmr.codegen.floatmath): compiled by the host's
gcc and called through ctypes, each is within a few ulp of the correctly rounded value over
the arguments a controller meets, keeps C's special values, and the generated float library
uses them instead of libm's (the board computes the same bits: tests/test_codegen_pil.py)."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest

from ddmr.codegen import floatmath
from ddmr.codegen.emit import generate
from ddmr.codegen.library import scenario_for

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

BINARY = {"pow", "atan2"}
# worst ulp measured over these arguments: exp 0.85, log 0.70, sin 1.3, cos 1.2, tanh 1.2,
# atan 2.0, atan2 2.7, pow 1.8 (y ln x in about twice float's precision)
ULPS = {"exp": 1.0, "log": 1.0, "pow": 2.5, "sin": 1.5, "cos": 1.5, "tanh": 1.5, "atan": 2.5,
        "atan2": 3.0}
RANGES = {"exp": (-20, 20), "log": (1e-6, 100), "pow": (0, 10), "sin": (-10, 10),
          "cos": (-10, 10), "tanh": (-5, 5), "atan": (-10, 10), "atan2": (-2, 2)}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    calls = " ".join(f"ddmr_{n}f(" for n in floatmath.OWN)
    wrappers = "".join(
        f"float f_{n}(float x, float y) {{ return ddmr_{n}f(x, y); }}\n" if n in BINARY else
        f"float f_{n}(float x) {{ return ddmr_{n}f(x); }}\n" for n in floatmath.OWN)
    src = ("#include <math.h>\n#include <stdint.h>\n" + floatmath.definitions(calls)
           + "\n" + wrappers)
    d = tmp_path_factory.mktemp("floatmath")
    (d / "m.c").write_text(src)
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion",
                    "-O2", "-fPIC", "-shared", "-o", str(d / "m.so"), str(d / "m.c")],
                   check=True, capture_output=True, text=True)
    so = ctypes.CDLL(str(d / "m.so"))
    for n in floatmath.OWN:
        fn = getattr(so, f"f_{n}")
        fn.restype = ctypes.c_float
        fn.argtypes = [ctypes.c_float] * (2 if n in BINARY else 1)
    return so


def _ulp(x: float) -> float:
    return 2.0 ** (math.frexp(x)[1] - 24) if x else 2.0 ** -149


@pytest.mark.parametrize("name", floatmath.OWN)
def test_each_function_is_within_a_few_ulp(lib, name):
    rng = np.random.default_rng(7)
    lo, hi = RANGES[name]
    xs = np.float32(rng.uniform(lo, hi, 4000))
    ys = np.float32(rng.uniform(0.1 if name == "pow" else -2, 3 if name == "pow" else 2, 4000))
    fn, exact = getattr(lib, f"f_{name}"), getattr(math, name)
    worst = 0.0
    for x, y in zip(xs.tolist(), ys.tolist()):
        want = exact(x, y) if name in BINARY else exact(x)
        got = fn(x, y) if name in BINARY else fn(x)
        worst = max(worst, abs(got - want) / _ulp(want))
    assert worst <= ULPS[name], worst


def test_special_values_are_cs(lib):
    inf, nan = math.inf, math.nan
    assert lib.f_exp(0.0) == 1.0 and lib.f_exp(-inf) == 0.0 and lib.f_exp(100.0) == inf
    assert lib.f_log(1.0) == 0.0 and lib.f_log(0.0) == -inf and math.isnan(lib.f_log(-1.0))
    assert lib.f_log(1e-40) == pytest.approx(math.log(1e-40), rel=1e-6)  # a subnormal
    assert lib.f_pow(0.0, 0.5) == 0.0 and lib.f_pow(2.0, 0.0) == 1.0
    assert lib.f_pow(-2.0, 3.0) == -8.0 and math.isnan(lib.f_pow(-2.0, 0.5))
    assert lib.f_pow(10.0, 40.0) == inf and lib.f_pow(10.0, -50.0) == 0.0
    assert lib.f_pow(inf, 0.5) == inf and lib.f_pow(0.5, 2e7) == 0.0
    assert lib.f_sin(0.0) == 0.0 and lib.f_cos(0.0) == 1.0 and math.isnan(lib.f_sin(inf))
    assert lib.f_tanh(30.0) == 1.0 and lib.f_tanh(-50.0) == -1.0 and lib.f_tanh(0.0) == 0.0
    assert lib.f_atan(inf) == pytest.approx(math.pi / 2) and math.isnan(lib.f_atan(nan))
    assert math.copysign(1.0, lib.f_atan2(-0.0, 1.0)) == -1.0
    assert lib.f_atan2(0.0, -1.0) == pytest.approx(math.pi)
    assert lib.f_atan2(-0.0, -1.0) == pytest.approx(-math.pi)
    assert lib.f_atan2(1.0, 0.0) == pytest.approx(math.pi / 2)
    assert lib.f_atan2(-1.0, -1.0) == pytest.approx(-3 * math.pi / 4)


def test_the_float_library_calls_its_own_and_the_double_one_libms():
    sc = scenario_for("thesis", "thesis-circle")
    c_float = generate(sc, "float").files["ddmr_controller.c"]
    c_double = generate(sc, "double").files["ddmr_controller.c"]
    for name in ("exp", "pow", "log", "tanh", "cos", "sin", "atan2"):
        assert f"static float ddmr_{name}f(" in c_float and f"ddmr_{name}f(" not in c_double
        assert f" {name}f(" not in c_float and f"{name}(" in c_double
    assert "ddmr_atanf" in c_float  # atan2's own helper
