"""Processor-in-the-loop: the float library cross-compiled for a Cortex-M4F with Debian's
``gcc-arm-none-eabi`` and newlib, run under ``qemu-system-arm -M netduinoplus2`` (an STM32F405)
with semihosting, and the same replay built for the host, so the two can be compared bit for
bit; the sizes of the library, whether libm is linked and whether anything calls the
double-precision soft-float routines; and the instructions one control step executes, counted
from QEMU's one-instruction-per-block execution trace (docs/codegen.md).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ddmr.codegen import firmware
from ddmr.codegen.emit import Generated

__all__ = [
    "CROSS",
    "FLOAT_FLAGS",
    "QEMU",
    "TARGET_FLAGS",
    "Firmware",
    "build_firmware",
    "build_host_replay",
    "count_step_instructions",
    "host_step_instructions",
    "recorded_inputs",
    "run_firmware",
    "run_program",
    "tools_missing",
]

CROSS = "arm-none-eabi-gcc"
QEMU = "qemu-system-arm"
TARGET_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os")
FLOAT_FLAGS = ("-Wdouble-promotion", "-fsingle-precision-constant")
WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Werror")
_FUSED = re.compile(r"\bv(fma|fms|fnma|fnms)\.f32\b")
_SOFT_DOUBLE = re.compile(r"\b__aeabi_(d\w+|f2d|l2d|ul2d|i2d|ui2d)\b")
_QEMU_ARGS = ("-M", "netduinoplus2", "-nographic", "-monitor", "none", "-serial", "none",
              "-semihosting-config", "enable=on,target=native")


def recorded_inputs(scenario, n_steps: int):
    """The first ``n_steps`` samples of the simulator's run of ``scenario`` as the replay's
    inputs (``firmware.inputs_header``): rows (t, state, then the motors' currents with
    actuators), the references, and with encoders their counts (else None)."""
    import math

    import numpy as np

    from ddmr.kernel.references import tracking_reference
    from ddmr.sim.inputs import build_inputs
    from ddmr.sim.simulate import simulate

    res, inputs = simulate(scenario, record=1), build_inputs(scenario)
    currents = (np.column_stack([res.signal("i_r"), res.signal("i_l")]) if inputs.actuators
                else np.zeros((len(res.t), 0)))
    rows = [(res.t[k], *res.states[k], *currents[k]) for k in range(n_steps)]
    refs = [tracking_reference(inputs.ref_kind, inputs.refp, res.t[k]) for k in range(n_steps)]
    counts = None
    if inputs.sensing:
        per_turn = scenario.sensing.encoders.counts
        counts = [tuple(math.floor(phi * per_turn / (2.0 * math.pi)) for phi in res.states[k][3:5])
                  for k in range(n_steps)]
    return rows, refs, counts


def tools_missing() -> list[str]:
    """The cross compiler's and QEMU's executables that are not on PATH."""
    return [tool for tool in (CROSS, QEMU, "arm-none-eabi-size", "arm-none-eabi-nm",
                              "arm-none-eabi-objdump")
            if shutil.which(tool) is None]


@dataclass(frozen=True)
class Firmware:
    elf: Path
    library_sizes: dict[str, int]  # .text, .data, .bss of ddmr_controller.o
    firmware_sizes: dict[str, int]  # of the whole firmware (harness, newlib, inputs)
    libm_functions: tuple[str, ...]  # libm's functions the firmware links
    soft_double: tuple[str, ...]  # double-precision soft-float routines the library calls
    fused: tuple[str, ...]  # fused multiply-add instructions in the library (none: c99)


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, **kwargs)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])} … failed:\n{done.stdout}{done.stderr}")
    return done


def _sizes(path: Path) -> dict[str, int]:
    out = _run(["arm-none-eabi-size", "-B", str(path)]).stdout.splitlines()[1].split()
    return {"text": int(out[0]), "data": int(out[1]), "bss": int(out[2])}


def _write(generated: Generated, workdir: Path, inputs, refs, counts=None) -> None:
    workdir.mkdir(parents=True, exist_ok=True)
    for name, text in generated.files.items():
        (workdir / name).write_text(text, encoding="utf-8")
    (workdir / "pil_inputs.h").write_text(firmware.inputs_header(inputs, refs, counts))
    (workdir / "pil_main.c").write_text(firmware.main_source(generated))
    (workdir / "startup.c").write_text(firmware.STARTUP)
    (workdir / "link.ld").write_text(firmware.LINKER_SCRIPT)


def build_firmware(generated: Generated, workdir: Path, inputs, refs, counts=None) -> Firmware:
    """Cross-compile the float library (warnings are errors) and link the replay firmware
    (inputs, refs, counts: as ``firmware.inputs_header`` takes them)."""
    if generated.precision != "float":
        raise ValueError("the target build is the float library")
    _write(generated, workdir, inputs, refs, counts)
    flags = [*WARNINGS, *TARGET_FLAGS, *FLOAT_FLAGS]
    obj = workdir / "ddmr_controller.o"
    _run([CROSS, *flags, "-c", str(workdir / "ddmr_controller.c"), "-o", str(obj)])
    soft = sorted(set(_SOFT_DOUBLE.findall(_run(["arm-none-eabi-nm", "-u", str(obj)]).stdout)))
    elf = workdir / "pil.elf"
    harness = [*TARGET_FLAGS, "-std=c99", "-Wall", "-Wextra", "-DDDMR_TARGET"]
    _run([CROSS, *harness, "--specs=rdimon.specs", "-nostartfiles",
          "-T", str(workdir / "link.ld"), "-Wl,--gc-sections", "-o", str(elf),
          str(workdir / "startup.c"), str(workdir / "pil_main.c"), str(obj),
          _run([CROSS, *TARGET_FLAGS, "-print-file-name=rdimon-crt0.o"]).stdout.strip(),
          "-lm", "-lc", "-lrdimon"])
    symbols = _run(["arm-none-eabi-nm", str(elf)]).stdout
    undefined = _run(["arm-none-eabi-nm", "-u", str(obj)]).stdout.split()
    libm = tuple(sorted(s for s in undefined if s in _defined(symbols) and s.endswith("f")
                        and not s.startswith("__")))
    fused = tuple(sorted(set(_FUSED.findall(_run(["arm-none-eabi-objdump", "-d",
                                                  str(obj)]).stdout))))
    return Firmware(elf=elf, library_sizes=_sizes(obj), firmware_sizes=_sizes(elf),
                    libm_functions=libm, soft_double=tuple(f"__aeabi_{s}" for s in soft),
                    fused=tuple(f"v{f}.f32" for f in fused))


def _defined(nm_output: str) -> set[str]:
    return {parts[2] for parts in (line.split() for line in nm_output.splitlines())
            if len(parts) == 3 and parts[1] in "TtWw"}


def run_firmware(fw: Firmware, timeout: float = 300.0) -> str:
    """The firmware's output under QEMU (semihosting)."""
    return _run([QEMU, *_QEMU_ARGS, "-kernel", str(fw.elf)], timeout=timeout).stdout


def build_host_replay(generated: Generated, workdir: Path, inputs, refs, counts=None) -> str:
    """The same replay compiled for the host (gcc, -O2, warnings are errors) and its output."""
    _write(generated, workdir, inputs, refs, counts)
    exe = workdir / "replay"
    extra = list(FLOAT_FLAGS) if generated.precision == "float" else []
    _run(["gcc", *WARNINGS, "-O2", *extra, "-o", str(exe), str(workdir / "pil_main.c"),
          str(workdir / "ddmr_controller.c"), "-lm"])
    return _run([str(exe)]).stdout


def run_program(source: str, workdir: Path, timeout: float = 300.0) -> tuple[str, str]:
    """A self-contained C program (``main`` printing to stdout; it calls
    ``initialise_monitor_handles()`` first under ``#ifdef DDMR_TARGET``) built for the target
    with the float flags and run under QEMU, and built for the host with gcc -O2 and run:
    (the board's output, the host's)."""
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "program.c").write_text(source)
    (workdir / "startup.c").write_text(firmware.STARTUP)
    (workdir / "link.ld").write_text(firmware.LINKER_SCRIPT)
    elf, exe = workdir / "program.elf", workdir / "program"
    _run([CROSS, *WARNINGS, *TARGET_FLAGS, *FLOAT_FLAGS, "-DDDMR_TARGET", "--specs=rdimon.specs",
          "-nostartfiles", "-T", str(workdir / "link.ld"), "-Wl,--gc-sections", "-o", str(elf),
          str(workdir / "startup.c"), str(workdir / "program.c"),
          _run([CROSS, *TARGET_FLAGS, "-print-file-name=rdimon-crt0.o"]).stdout.strip(),
          "-lm", "-lc", "-lrdimon"])
    _run(["gcc", *WARNINGS, "-O2", *FLOAT_FLAGS, "-o", str(exe), str(workdir / "program.c"),
          "-lm"])
    board = _run([QEMU, *_QEMU_ARGS, "-kernel", str(elf)], timeout=timeout).stdout
    return board, _run([str(exe)], timeout=timeout).stdout


def count_step_instructions(fw: Firmware, workdir: Path, timeout: float = 600.0) -> list[int]:
    """Instructions executed by each control step: QEMU runs one instruction per translation
    block (``-singlestep``) and logs each block it executes (``-d exec,nochain``); those between
    the two ``pil_mark`` calls around a step are the step's (the marker's own few included)."""
    nm = _run(["arm-none-eabi-nm", str(fw.elf)]).stdout
    mark = next(int(p[0], 16) & ~1 for p in (line.split() for line in nm.splitlines())
                if len(p) == 3 and p[2] == "pil_mark")
    log = workdir / "exec.log"
    _run([QEMU, *_QEMU_ARGS, "-singlestep", "-d", "exec,nochain", "-D", str(log), "-kernel",
          str(fw.elf)], timeout=timeout)
    counts: list[int] = []
    inside, n = False, 0
    pattern = re.compile(r"/([0-9a-f]{8})/")
    with log.open() as trace:
        for line in trace:
            match = pattern.search(line)
            if not match:
                continue
            n += 1
            if int(match.group(1), 16) == mark:
                if inside:
                    counts.append(n)
                inside, n = not inside, 0
    return counts


def host_step_instructions(workdir: Path, n_steps: int) -> float:
    """Instructions per step of the host replay built by ``build_host_replay`` in ``workdir``,
    counted by ``valgrind --tool=callgrind`` inside ``ddmr_controller_step`` only (repeats
    exactly, so it tracks a change between versions)."""
    out = workdir / "callgrind.out"
    done = _run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                 "--toggle-collect=ddmr_controller_step", str(workdir / "replay")])
    match = re.search(r"Collected : (\d+)", done.stderr)
    if match is None:
        raise RuntimeError(f"callgrind reported no count:\n{done.stderr[-2000:]}")
    return int(match.group(1)) / n_steps
