"""One kernel function on its own as C: ``double name(double a0, ...)`` returning its scalar
result, or writing a tuple result through ``double *out``. The tests translate single building
blocks (``surfaces.sign``, the GFT surface, the reaching law) this way and compare them with
the compiled Python at chosen points; docs/codegen.md shows one."""

from __future__ import annotations

from ddmr.codegen.floatmath import definitions
from ddmr.codegen.prune import prune
from ddmr.codegen.translate import Translator
from ddmr.codegen.values import Const, Real, Scalar, Tup, as_expr, leaves

__all__ = ["standalone"]


def standalone(fn, shapes: tuple[int | None, ...], precision: str = "double",
               name: str = "f", constants: dict[int, object] | None = None) -> str:
    """C source of ``fn`` as ``void name(const ddmr_real *a0, …, ddmr_real *out)``: shape
    None is a number (``ddmr_real a<i>``), n a tuple of n (``const ddmr_real *a<i>``);
    ``constants`` fixes arguments at translation time (index -> value, e.g. ``mvec.PACKED``)."""
    real = Real(precision)
    tr = Translator(real)
    constants = constants or {}
    args, params = [], []
    for i, shape in enumerate(shapes):
        if i in constants:
            args.append(Const(constants[i]))
        elif shape is None:
            params.append(f"ddmr_real a{i}")
            args.append(Scalar(f"a{i}"))
        else:
            params.append(f"const ddmr_real *a{i}")
            args.append(Tup(tuple(Scalar(f"a{i}[{j}]") for j in range(shape))))
    result = tr.call(fn, args)
    for j, value in enumerate(leaves(result) if isinstance(result, Tup) else [result]):
        tr.emit(f"out[{j}] = {as_expr(value, real).expr};")
    body = "\n".join(prune(tr.lines))
    signature = ", ".join(params + ["ddmr_real *out"])
    own = definitions(body) if real.single else ""
    return (f"#include <math.h>\n#include <stdbool.h>\n#include <stdint.h>\n"
            f"typedef {real.precision} ddmr_real;\n{own}"
            f"void {name}({signature})\n{{\n{body}\n}}\n")
