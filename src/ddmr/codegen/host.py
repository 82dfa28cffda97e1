"""Software-in-the-loop: the generated C compiled by the host's gcc into a shared library and
driven from Python through ctypes (docs/codegen.md).

``HostController(generated, workdir)`` writes the files, compiles them with
``-std=c99 -Wall -Wextra -Werror -O2`` (warnings are errors, so a translation that gcc frowns
on fails here) and exposes ``step`` and ``reference`` on the library's structs. ``closed_loop``
runs the C controller on the ddmr plant: the kernel's RK4 step, called from Python.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ddmr.codegen.emit import REFERENCE_FIELDS, STATE_FIELDS, Generated
from ddmr.errors import UserError

__all__ = ["HOST_FLAGS", "HostController", "closed_loop", "compile_host"]

HOST_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2")


def compile_host(generated: Generated, workdir: Path) -> Path:
    """Write ``generated`` into ``workdir`` and build ``libddmr_controller.so`` there."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise UserError("gcc not found: the host build needs a C compiler")
    workdir.mkdir(parents=True, exist_ok=True)
    for name, text in generated.files.items():
        (workdir / name).write_text(text, encoding="utf-8")
    lib = workdir / "libddmr_controller.so"
    cmd = [gcc, *HOST_FLAGS, "-fPIC", "-shared", "-o", str(lib),
           str(workdir / "ddmr_controller.c"), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"gcc failed:\n{done.stderr}")
    return lib


def _structs(generated: Generated):
    real = ctypes.c_float if generated.precision == "float" else ctypes.c_double
    sizes = {k: max(v, 1) for k, v in generated.sizes.items()}

    wheels = ([("count_r", ctypes.c_int32), ("count_l", ctypes.c_int32)]
              + [(f, real) for f in STATE_FIELDS if not f.startswith("phi_") or "dot" in f]
              if generated.encoders else [(f, real) for f in STATE_FIELDS])
    currents = [("i_r", real), ("i_l", real)] if generated.actuators else []
    drive = ([("V_r", real), ("V_l", real), ("current_limited", ctypes.c_bool),
              ("voltage_limited", ctypes.c_bool)] if generated.actuators else [])

    class Inputs(ctypes.Structure):
        _fields_ = [("t", real)] + wheels + currents

    class Reference(ctypes.Structure):
        _fields_ = [(f, real) for f in REFERENCE_FIELDS]

    class State(ctypes.Structure):
        _fields_ = [("cascade", real * sizes["cm"]), ("outer", real * sizes["om"]),
                    ("inner", real * sizes["im"])] + [
                        (block, real * sizes[key]) for block, key in (("sense", "sm"), ("held", "hm"))
                        if generated.sizes[key]]

    class Outputs(ctypes.Structure):
        _fields_ = [("tau_r", real), ("tau_l", real)] + drive + [
                    ("guard_count", ctypes.c_uint32),
                    ("saturated", ctypes.c_bool),
                    ("channels", real * len(generated.channels))]

    return Inputs, Reference, State, Outputs


class HostController:
    """The generated controller, compiled for the host and loaded."""

    def __init__(self, generated: Generated, workdir: Path):
        self.generated = generated
        self.lib = ctypes.CDLL(str(compile_host(generated, workdir)))
        self.Inputs, self.Reference, self.State, self.Outputs = _structs(generated)
        self.state = self.State()
        self.lib.ddmr_controller_init(ctypes.byref(self.state))

    def step(self, t: float, X, ref, counts=(0, 0), currents=(0.0, 0.0)
             ) -> tuple[float, float, np.ndarray, int, bool]:
        """(τ_r, τ_l, channels, guard count, saturated) for state X (7) and reference ref (9);
        with encoders, their counts (X's wheel angles unused), with actuators the motors'
        currents [A] (``self.last`` holds the whole output struct)."""
        inputs = self.Inputs(t=float(t))
        for f, x in zip(STATE_FIELDS, X[:7]):
            if hasattr(inputs, f):
                setattr(inputs, f, float(x))
        if self.generated.encoders:
            inputs.count_r, inputs.count_l = (int(c) for c in counts)
        if self.generated.actuators:
            inputs.i_r, inputs.i_l = (float(i) for i in currents)
        reference = self.Reference(*(float(r) for r in ref))
        out = self.last = self.Outputs()
        self.lib.ddmr_controller_step(ctypes.byref(self.state), ctypes.byref(inputs),
                                      ctypes.byref(reference), ctypes.byref(out))
        return (out.tau_r, out.tau_l, np.array(out.channels[:]), int(out.guard_count),
                bool(out.saturated))

    def reference(self, t: float) -> tuple[float, ...]:
        """The on-board reference at t [s] (``ddmr_reference``)."""
        if not self.generated.onboard_reference:
            raise UserError("this scenario's reference is not generated")
        reference = self.Reference()
        self.lib.ddmr_reference.argtypes = None
        real = ctypes.c_float if self.generated.precision == "float" else ctypes.c_double
        self.lib.ddmr_reference(real(t), ctypes.byref(reference))
        return tuple(getattr(reference, f) for f in REFERENCE_FIELDS)


def closed_loop(controller: HostController, inputs, n_steps: int) -> np.ndarray:
    """States (n_steps + 1, 7) of the plant ``inputs.P`` driven by the C controller, the
    reference computed on the board, over n_steps control periods of ``inputs.substeps`` RK4
    steps each (``ddmr.kernel.plant.rk4_step``, as the simulator's loop takes them: the heading's
    trig from libm at each sample, carried through the substeps; no disturbance)."""
    import math

    from ddmr.kernel.plant import rk4_step

    T, substeps = inputs.T, inputs.substeps
    h = T / substeps
    X = np.array(inputs.X0, dtype=np.float64)
    states = np.empty((n_steps + 1, 7))
    states[0] = X
    for k in range(n_steps):
        t = k * T
        tau_r, tau_l, _, _, _ = controller.step(t, X, controller.reference(t))
        c, s = math.cos(X[2]), math.sin(X[2])
        for _ in range(substeps):
            c, s = rk4_step(inputs.P, X, c, s, tau_r, tau_l, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, h)
        states[k + 1] = X
    return states
