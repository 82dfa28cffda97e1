"""Processor-in-the-loop: the float library cross-compiled for a Cortex-M4F, warning-free,
without a double-precision soft-float call, run under QEMU's STM32F405 board model on a
recorded input sequence, computes the host float build's bits; and its cost per control step
(docs/codegen.md). Without the cross toolchain or QEMU these tests skip, except in CI (the
environment variable CI set), where they fail: .ci/run installs both."""

from __future__ import annotations

import os
import shutil
import struct

import numpy as np
import pytest

from ddmr.codegen import target
from ddmr.codegen.emit import generate
from ddmr.codegen.library import scenario_for

MISSING = target.tools_missing() + ([] if shutil.which("gcc") else ["gcc"])
if MISSING and os.environ.get("CI"):
    pytest.fail(f"CI must install the cross toolchain and QEMU (.ci/run); missing: "
                f"{', '.join(MISSING)}", pytrace=False)
pytestmark = pytest.mark.skipif(
    bool(MISSING), reason=f"{', '.join(MISSING)} not installed (apt-get install "
    f"gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")

N_STEPS = 200


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    sc = scenario_for("thesis", "thesis-circle")
    sc = sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": N_STEPS * 1e-3})})
    rows, refs, _ = target.recorded_inputs(sc, N_STEPS)
    generated = generate(sc, "float")
    work = tmp_path_factory.mktemp("pil")
    fw = target.build_firmware(generated, work, rows, refs)
    host = target.build_host_replay(generated, work / "host", rows, refs)
    return fw, target.run_firmware(fw), host, work


def _values(lines: list[str]) -> np.ndarray:
    return np.array([[struct.unpack("f", struct.pack("I", int(x, 16)))[0]
                      for j, x in enumerate(line.split()) if j not in (2, 3)] for line in lines])


def test_the_library_is_small_calls_no_soft_double_and_no_libm_elementary_function(built):
    fw, _, _, _ = built
    assert fw.soft_double == ()
    assert fw.fused == ()  # no fused multiply-add: -std=c99 is -ffp-contract=off
    assert fw.library_sizes["data"] == 0 and fw.library_sizes["bss"] == 0  # no mutable global
    assert 1000 < fw.library_sizes["text"] < 8192, fw.library_sizes
    # the float build's exp, log, pow, sin, cos, tanh, atan, atan2 are its own
    # (ddmr.codegen.floatmath); what it may still take from libm rounds exactly
    assert set(fw.libm_functions) <= {"sqrtf", "floorf", "ceilf", "truncf", "fabsf"}, \
        fw.libm_functions


def test_the_board_computes_the_hosts_float_bits(built):
    _, board, host, _ = built
    board_lines, host_lines = board.splitlines(), host.splitlines()
    assert len(board_lines) == len(host_lines) == N_STEPS
    # every output (torques, guard count, saturation, every channel) at every step
    assert board_lines == host_lines
    assert np.isfinite(_values(board_lines)).all()


def test_instructions_per_step_on_the_target(built):
    fw, _, _, work = built
    counts = target.count_step_instructions(fw, work)
    assert len(counts) == N_STEPS
    # measured 1886 (the first step), at most 2562 over 1000 steps; docs/codegen.md turns it
    # into cycles
    assert 1500 < counts[0] < counts[1] and max(counts) < 4000, (counts[:3], max(counts))


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_host_instruction_count_repeats_exactly(built):
    _, _, _, work = built
    first = target.host_step_instructions(work / "host", N_STEPS)
    assert target.host_step_instructions(work / "host", N_STEPS) == first
    assert 500 < first < 4000, first


def _board_replay(scenario: str, work):
    """The float build of the thesis cascade on ``scenario`` on the board and on the host."""
    sc = scenario_for("thesis", scenario)
    sc = sc.model_copy(update={"sim": sc.sim.model_copy(update={"t_final": N_STEPS * 1e-3})})
    generated = generate(sc, "float")
    rows, refs, counts = target.recorded_inputs(sc, N_STEPS)
    fw = target.build_firmware(generated, work, rows, refs, counts)
    host = target.build_host_replay(generated, work / "host", rows, refs, counts)
    return generated, fw, target.run_firmware(fw).splitlines(), host.splitlines()


@pytest.mark.parametrize("scenario", ["pioneer-3dx-circle", "thesis-circle-encoders"])
def test_with_limits_motors_or_encoders_the_board_computes_the_hosts_bits(scenario, tmp_path):
    """pioneer-3dx-circle: the robot's [limits] and [actuators] (the outputs' channels hold the
    voltages and the limit flags); thesis-circle-encoders: int32 counts and odometry."""
    generated, fw, board, host = _board_replay(scenario, tmp_path)
    assert generated.actuators == (scenario == "pioneer-3dx-circle")
    assert generated.encoders == (scenario == "thesis-circle-encoders")
    assert fw.soft_double == () and fw.fused == ()
    assert len(board) == N_STEPS and board == host


_PROBE = """#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
@DEFINITIONS@
#ifdef DDMR_TARGET
extern void initialise_monitor_handles(void);
#endif
static unsigned long bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return (unsigned long)u;
}
static uint32_t seed = 12345u;
static float uniform(float lo, float hi) /* the same sequence on both targets */
{
    seed = seed * 1664525u + 1013904223u;
    return lo + (hi - lo) * (float)(seed >> 8) * (1.0f / 16777216.0f);
}
int main(void)
{
    int k;
#ifdef DDMR_TARGET
    initialise_monitor_handles();
#endif
    for (k = 0; k < 1000; ++k) {
        const float e = uniform(-20.0f, 20.0f), l = uniform(0.0f, 100.0f);
        const float b = uniform(0.0f, 10.0f), p = uniform(0.1f, 3.0f), a = uniform(-10.0f, 10.0f);
        const float h = uniform(-5.0f, 5.0f), y = uniform(-2.0f, 2.0f), x = uniform(-2.0f, 2.0f);
        printf("%08lx %08lx %08lx %08lx %08lx %08lx %08lx %08lx\\n", bits(ddmr_expf(e)),
               bits(ddmr_logf(l)), bits(ddmr_powf(b, p)), bits(ddmr_sinf(a)), bits(ddmr_cosf(a)),
               bits(ddmr_tanhf(h)), bits(ddmr_atanf(a)), bits(ddmr_atan2f(y, x)));
    }
    return 0;
}
"""


def test_the_float_builds_own_functions_give_the_same_bits_on_board_and_host(tmp_path):
    """Each of ddmr_expf … ddmr_atan2f on 1000 arguments: the board's bits are the host's
    (with newlib's and glibc's expf, sinf, powf, … instead, 365 of the 1000 lines differ)."""
    from ddmr.codegen import floatmath

    calls = " ".join(f"ddmr_{name}f(" for name in floatmath.OWN)
    board, host = target.run_program(
        _PROBE.replace("@DEFINITIONS@", floatmath.definitions(calls)), tmp_path)
    assert len(board.splitlines()) == 1000 and board == host
