"""The processor-in-the-loop harness around the generated library: a bare-metal firmware for
the STM32F405 (Cortex-M4F) that QEMU's ``netduinoplus2`` board model runs, replaying a recorded
input sequence and printing every output's bits through ARM semihosting
(``ddmr.codegen.target`` builds and runs it; docs/codegen.md).

The startup code is an emulator's: the vector table sits at the start of flash, the code
there too, the data and stack in SRAM, which QEMU's ELF loader fills directly (a board's
startup would copy .data from flash). Before any floating-point instruction it gives the FPU
full access (CPACR), then hands over to newlib's semihosting crt0 (``rdimon.specs``).
"""

from __future__ import annotations

import struct

__all__ = ["LINKER_SCRIPT", "STARTUP", "inputs_header", "main_source"]

LINKER_SCRIPT = """\
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
ENTRY(Reset_Handler)
SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : { *(.text*) *(.rodata*) *(.glue_7*) *(.eh_frame*) KEEP(*(.init)) KEEP(*(.fini))
              . = ALIGN(4); } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .init_array : { __init_array_start = .; KEEP(*(.init_array*)); __init_array_end = .; } > FLASH
    .fini_array : { KEEP(*(.fini_array*)) } > FLASH
    .data : { *(.data*) . = ALIGN(4); } > RAM
    .bss : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); __bss_end__ = .; } > RAM
    end = .;
    __end__ = .;
    __stack = ORIGIN(RAM) + LENGTH(RAM);
    __StackTop = __stack;
}
"""

STARTUP = """\
/* Emulator startup: vector table, FPU on, then newlib's crt0 (_start). */
#include <stdint.h>
extern void _start(void);
extern uint32_t __StackTop;
void Reset_Handler(void);
void Default_Handler(void);
__attribute__((section(".isr_vector"), used))
void (*const vector_table[16])(void) = {
    (void (*)(void))(&__StackTop), Reset_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, 0, 0, 0, 0, Default_Handler,
    Default_Handler, 0, Default_Handler, Default_Handler,
};
void Reset_Handler(void)
{
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20); /* CPACR: CP10, CP11 full access */
    __asm volatile("dsb\\n\\tisb");
    _start();
    for (;;) {
    }
}
void Default_Handler(void)
{
    for (;;) {
    }
}
void _init(void); /* newlib's init/fini hooks, empty (no crti.o without the start files) */
void _fini(void);
void _init(void)
{
}
void _fini(void)
{
}
"""

_MAIN = """\
/* Replays the recorded inputs through the controller; prints the bits of every output. */
#include <stdio.h>
#include <string.h>
#include "ddmr_controller.h"
#include "pil_inputs.h"
#ifdef DDMR_TARGET
extern void initialise_monitor_handles(void);
#endif
/* The instruction counter brackets each step between two calls of this marker. */
__attribute__((noinline)) void pil_mark(int where)
{
    __asm volatile("" : : "r"(where) : "memory");
}
static unsigned long bits(ddmr_real x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return (unsigned long)u;
}
int main(void)
{
    static ddmr_controller_state state;
    ddmr_outputs out;
    int k, j;
#ifdef DDMR_TARGET
    initialise_monitor_handles();
#endif
    ddmr_controller_init(&state);
    for (k = 0; k < PIL_N; ++k) {
        ddmr_inputs in;
        memset(&in, 0, sizeof in);
@INPUTS@        const ddmr_reference_sample ref = {PIL_REF[k][0], PIL_REF[k][1], PIL_REF[k][2],
                                           PIL_REF[k][3], PIL_REF[k][4], PIL_REF[k][5],
                                           PIL_REF[k][6], PIL_REF[k][7], PIL_REF[k][8]};
        pil_mark(1);
        ddmr_controller_step(&state, &in, &ref, &out);
        pil_mark(2);
        printf("%08lx %08lx %lu %d", bits(out.tau_r), bits(out.tau_l),
               (unsigned long)out.guard_count, (int)out.saturated);
        for (j = 0; j < DDMR_N_CHANNELS; ++j) {
            printf(" %08lx", bits(out.channels[j]));
        }
        printf("\\n");
    }
    return 0;
}
"""


def main_source(generated) -> str:
    """The replay's main for ``generated``'s inputs: each row of ``PIL_IN`` is (t, x, y, θ,
    φ_r, φ_l, φ̇_r, φ̇_l) then, with actuators, the currents (i_r, i_l); with encoders
    ``PIL_COUNTS`` holds the counts (built for the target with DDMR_TARGET, for the host
    without)."""
    fields = ["t", "x", "y", "theta", "phi_r", "phi_l", "phi_r_dot", "phi_l_dot"]
    lines = []
    for j, name in enumerate(fields + (["i_r", "i_l"] if generated.actuators else [])):
        if not (generated.encoders and name in ("phi_r", "phi_l")):
            lines.append(f"        in.{name} = PIL_IN[k][{j}];")
    if generated.encoders:
        lines += ["        in.count_r = PIL_COUNTS[k][0];", "        in.count_l = PIL_COUNTS[k][1];"]
    return _MAIN.replace("@INPUTS@", "\n".join(lines) + "\n")


def _row(values) -> str:
    # each value as the float's exact bits, a hex literal (reads back bit-equal)
    return "{" + ", ".join(float.hex(struct.unpack("f", struct.pack("f", v))[0]) + "f"
                           for v in values) + "}"


def inputs_header(inputs, refs, counts=None) -> str:
    """``pil_inputs.h``: the recorded rows (t, state, then any currents) and references,
    rounded to float, and the encoders' counts (int32) when given."""
    rows_in = ",\n    ".join(_row(r) for r in inputs)
    rows_ref = ",\n    ".join(_row(r) for r in refs)
    text = (f"/* Recorded inputs of a ddmr run, rounded to float. */\n#define PIL_N {len(inputs)}\n"
            f"static const ddmr_real PIL_IN[PIL_N][{len(inputs[0])}] = {{\n    {rows_in}\n}};\n"
            f"static const ddmr_real PIL_REF[PIL_N][9] = {{\n    {rows_ref}\n}};\n")
    if counts is not None:
        rows = ",\n    ".join(f"{{{int(a)}, {int(b)}}}" for a, b in counts)
        text += f"static const int32_t PIL_COUNTS[PIL_N][2] = {{\n    {rows}\n}};\n"
    return text
