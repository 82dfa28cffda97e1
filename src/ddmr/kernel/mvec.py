"""glibc's vector math library (libmvec), one value at a time, vectorisable by LLVM.

Every function here, say ``mvec.exp(x)``, returns lane 0 of libmvec's 4-lane AVX2 variant
(``_ZGVdN4v_exp``) applied to x. That is slower than nothing but not slower than libm, and it
buys two things:

* The call carries LLVM's ``vector-function-abi-variant`` attribute naming that 4-lane variant,
  so when a loop over the fast mode's lanes calls ``mvec.exp`` once per lane, LLVM's loop
  vectoriser replaces four calls by one vector call. A law written once, in scalar code, is then
  evaluated for four runs per call in fast mode (``ddmr.kernel.loop``).
* libmvec's lanes are independent (each lane's result depends on that lane's input only), so a
  run gets the same bits whether its value went through lane 0 of a broadcast (a single run) or
  through some lane of a vector call next to other runs (fast mode). Fast mode equals exact mode
  bit for bit without any fast-math.

Where libmvec or AVX2 is missing (``WIDTH == 1``) the functions are libm's, on both paths: still
bit-equal, slower in fast mode. Accuracy: libmvec is within 4 ulp of the correctly rounded value
(glibc manual, "Known Maximum Errors in Math Functions").

``libm_atan`` is libm's atan (the value the baseline laws have always used) with a 4-lane
variant that calls it four times, so that a loop calling it still vectorises; its values are
libm's on every path.

Packing. A single run evaluates a law one value at a time, on its chain of dependent
operations, where what counts is how soon results come back. ``each_exp(vm, (a, b, c, d))``
and its siblings evaluate several independent values at once: in a single run (``vm`` is
``PACKED``) in one libmvec call per four values, over lanes (``vm`` is ``LANEWISE``) one value
per call, which the vectoriser turns into one call per four lanes. Lane independence makes both
give the same bits. The loop passes the right ``vm`` to every law; a law that does not care
ignores it.
"""

from __future__ import annotations

import math

from numba import njit

from ddmr.kernel.jit import kernel_function

__all__ = ["WIDTH", "BACKEND", "exp", "log", "tanh", "pow", "cos", "sin", "cos_sin",
           "libm_atan", "PACKED", "LANEWISE", "each_exp", "each_log", "each_tanh", "each_pow",
           "VectorMath"]


def _libmvec_width() -> int:
    """4 when libmvec's AVX2 variants can be called in this process, else 1."""
    import llvmlite.binding as llvm
    import numba

    if numba.config.CPU_NAME or numba.config.CPU_FEATURES:
        return 1  # code compiled for another CPU: the vector ABI cannot be assumed
    try:
        llvm.load_library_permanently("libmvec.so.1")
    except (RuntimeError, OSError):
        return 1
    return 4 if llvm.get_host_cpu_features().get("avx2", False) else 1


WIDTH = _libmvec_width()
BACKEND = "libmvec-avx2" if WIDTH > 1 else "scalar-libm"
_ATTRIBUTES = ("noinline", "nounwind", "readnone")  # llvmlite's known function attributes
_EXTRA_ATTRIBUTES = ("speculatable", "willreturn")  # written as they are into the IR


def _set_attributes(fn, variant: str | None) -> None:
    for name in _ATTRIBUTES:
        fn.attributes.add(name)
    extra = list(_EXTRA_ATTRIBUTES)
    if variant is not None:
        extra.append(f'"vector-function-abi-variant"="{variant}"')
    for name in extra:
        set.add(fn.attributes, name)  # llvmlite checks names against a fixed list


def _lane0_wrapper(module, name: str, n_args: int):
    """``double ddmr_mvec_<name>(double…)``: lane 0 of libmvec's 4-lane ``name`` on the
    broadcast arguments, mapped to that 4-lane function for LLVM's vectoriser."""
    from llvmlite import ir
    from numba.core import cgutils

    scalar_name = f"ddmr_mvec_{name}"
    vector_name = f"_ZGVdN4{'v' * n_args}_{name}"
    if scalar_name in module.globals:
        return module.globals[scalar_name]
    dty = ir.DoubleType()
    vty = ir.VectorType(dty, WIDTH)
    vector_fn = cgutils.get_or_insert_function(module, ir.FunctionType(vty, [vty] * n_args),
                                               vector_name)
    fn = ir.Function(module, ir.FunctionType(dty, [dty] * n_args), scalar_name)
    fn.linkage = "linkonce_odr"  # one copy when numba links the modules of several functions
    _set_attributes(fn, f"_ZGV_LLVM_N{WIDTH}{'v' * n_args}_{scalar_name}({vector_name})")
    builder = ir.IRBuilder(fn.append_basic_block())
    vectors = []
    for arg in fn.args:
        vec = ir.Constant(vty, ir.Undefined)
        for lane in range(WIDTH):
            vec = builder.insert_element(vec, arg, ir.Constant(ir.IntType(32), lane))
        vectors.append(vec)
    out = builder.call(vector_fn, vectors)
    builder.ret(builder.extract_element(out, ir.Constant(ir.IntType(32), 0)))
    return fn


def _libm_wrapper(module, name: str):
    """``double ddmr_libm_<name>(double)`` calling libm, with a 4-lane variant that calls libm
    once per lane (so a loop calling it can vectorise around it; its values stay libm's)."""
    from llvmlite import ir
    from numba.core import cgutils

    scalar_name = f"ddmr_libm_{name}"
    vector_name = f"ddmr_libm_{name}_v4"
    if scalar_name in module.globals:
        return module.globals[scalar_name]
    dty = ir.DoubleType()
    vty = ir.VectorType(dty, 4)
    libm = cgutils.get_or_insert_function(module, ir.FunctionType(dty, [dty]), name)
    vector_fn = ir.Function(module, ir.FunctionType(vty, [vty]), vector_name)
    vector_fn.linkage = "linkonce_odr"
    _set_attributes(vector_fn, None)
    builder = ir.IRBuilder(vector_fn.append_basic_block())
    out = ir.Constant(vty, ir.Undefined)
    for lane in range(4):
        idx = ir.Constant(ir.IntType(32), lane)
        value = builder.call(libm, [builder.extract_element(vector_fn.args[0], idx)])
        out = builder.insert_element(out, value, idx)
    builder.ret(out)
    fn = ir.Function(module, ir.FunctionType(dty, [dty]), scalar_name)
    fn.linkage = "linkonce_odr"
    _set_attributes(fn, f"_ZGV_LLVM_N4v_{scalar_name}({vector_name})")
    builder = ir.IRBuilder(fn.append_basic_block())
    builder.ret(builder.call(libm, [fn.args[0]]))
    return fn


def _intrinsic(make_wrapper, name: str, n_args: int):
    from numba.core import types
    from numba.extending import intrinsic

    def codegen(context, builder, signature, args):
        fn = (make_wrapper(builder.module, name, n_args) if n_args
              else make_wrapper(builder.module, name))
        return builder.call(fn, args)

    if n_args == 2:
        def typer2(typingctx, x, y):
            return types.float64(types.float64, types.float64), codegen
        return intrinsic(typer2)

    def typer1(typingctx, x):
        return types.float64(types.float64), codegen
    return intrinsic(typer1)


@kernel_function
def _log_libm(x):
    """log x with log 0 = −inf and NaN below 0 (libmvec's convention) instead of an error."""
    return math.log(x) if x > 0.0 else (-math.inf if x == 0.0 else math.nan)


@kernel_function
def _pow_libm(x, y):
    return x ** y


if WIDTH > 1:
    exp = _intrinsic(_lane0_wrapper, "exp", 1)
    log = _intrinsic(_lane0_wrapper, "log", 1)
    tanh = _intrinsic(_lane0_wrapper, "tanh", 1)
    pow = _intrinsic(_lane0_wrapper, "pow", 2)  # noqa: A001 - libmvec's name
    cos = _intrinsic(_lane0_wrapper, "cos", 1)
    sin = _intrinsic(_lane0_wrapper, "sin", 1)
else:
    @kernel_function
    def exp(x):
        return math.exp(x)

    @kernel_function
    def tanh(x):
        return math.tanh(x)

    @kernel_function
    def cos(x):
        return math.cos(x)

    @kernel_function
    def sin(x):
        return math.sin(x)

    log = _log_libm
    pow = _pow_libm  # noqa: A001

libm_atan = _intrinsic(lambda module, name: _libm_wrapper(module, name), "atan", 0)


# --- the packing context ----------------------------------------------------------------------

class VectorMath:
    """How a law's independent transcendental values are evaluated: ``PACKED`` (several per
    libmvec call, a single run) or ``LANEWISE`` (one per call, over fast mode's lanes)."""

    def __init__(self, packed: bool):
        self.packed = packed

    def __repr__(self) -> str:
        return "PACKED" if self.packed else "LANEWISE"


PACKED = VectorMath(True)
LANEWISE = VectorMath(False)


def _register_context_type():
    from numba.core import types
    from numba.core.imputils import lower_constant
    from numba.extending import models, register_model, typeof_impl

    class VectorMathType(types.Type):
        def __init__(self, packed: bool):
            self.packed = packed
            super().__init__(name=f"VectorMath({'packed' if packed else 'lanewise'})")

    @typeof_impl.register(VectorMath)
    def _typeof(value, context):
        return VectorMathType(value.packed)

    register_model(VectorMathType)(models.OpaqueModel)

    @lower_constant(VectorMathType)
    def _constant(context, builder, ty, value):
        return context.get_constant_null(ty)

    return VectorMathType


VectorMathType = _register_context_type()


def _packed_call(name: str, n_args: int):
    """An intrinsic f(arg tuples…) -> tuple: libmvec's ``name`` on WIDTH values per call (the
    unused lanes of the last call repeat the first value)."""
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    symbol = f"_ZGVdN4{'v' * n_args}_{name}"

    def codegen(context, builder, signature, llargs):
        n = len(signature.args[0])
        vty = ir.VectorType(ir.DoubleType(), WIDTH)
        fn = cgutils.get_or_insert_function(builder.module,
                                            ir.FunctionType(vty, [vty] * n_args), symbol)
        columns = [[builder.extract_value(arg, j) for j in range(n)] for arg in llargs]
        results = []
        for start in range(0, n, WIDTH):
            vectors = []
            for column in columns:
                vec = ir.Constant(vty, ir.Undefined)
                for lane in range(WIDTH):
                    value = column[start + lane] if start + lane < n else column[start]
                    vec = builder.insert_element(vec, value, ir.Constant(ir.IntType(32), lane))
                vectors.append(vec)
            out = builder.call(fn, vectors)
            for lane in range(min(WIDTH, n - start)):
                results.append(builder.extract_element(out, ir.Constant(ir.IntType(32), lane)))
        return context.make_tuple(builder, signature.return_type, results)

    if n_args == 1:
        def typer1(typingctx, values):
            return types.UniTuple(types.float64, len(values))(values), codegen
        return intrinsic(typer1)

    def typer2(typingctx, bases, exponents):
        return types.UniTuple(types.float64, len(bases))(bases, exponents), codegen
    return intrinsic(typer2)


def _each(name: str, scalar, n_args: int):
    """``each_<name>(vm, values)`` (or ``(vm, bases, exponents)``): ``scalar`` of every value
    (see "Packing" above)."""
    from numba.core import errors
    from numba.extending import overload

    packed = _packed_call(name, n_args) if WIDTH > 1 else None

    if n_args == 1:
        def stub(vm, values):  # pragma: no cover - replaced in jit code
            raise NotImplementedError("each_* functions run inside compiled code only")
    else:
        def stub(vm, bases, exponents):  # pragma: no cover - replaced in jit code
            raise NotImplementedError("each_* functions run inside compiled code only")
    stub.__name__ = stub.__qualname__ = f"each_{name}"

    def check(vm):
        if not isinstance(vm, VectorMathType):
            raise errors.TypingError(f"each_{name}: the first argument must be mvec.PACKED or "
                                     f"mvec.LANEWISE")

    def generated(n: int):
        if n_args == 1:
            items = "".join(f"call(values[{j}]), " for j in range(n))
            src = f"def impl(vm, values):\n    return ({items})\n"
        else:
            items = "".join(f"call(bases[{j}], exponents[{j}]), " for j in range(n))
            src = f"def impl(vm, bases, exponents):\n    return ({items})\n"
        namespace = {"call": scalar}
        exec(src, namespace)  # noqa: S102 - generated from integers only
        return namespace["impl"]

    options = {"forceinline": True, "error_model": "numpy", "_nrt": False}
    if n_args == 1:
        @overload(stub, jit_options=options)
        def _impl1(vm, values):
            check(vm)
            if vm.packed and packed is not None:
                return lambda vm, values: packed(values)
            return generated(len(values))
    else:
        @overload(stub, jit_options=options)
        def _impl2(vm, bases, exponents):
            check(vm)
            if vm.packed and packed is not None:
                return lambda vm, bases, exponents: packed(bases, exponents)
            return generated(len(bases))
    return stub


each_exp = _each("exp", exp, 1)
each_log = _each("log", log, 1)
each_tanh = _each("tanh", tanh, 1)
each_pow = _each("pow", pow, 2)


@kernel_function
def cos_sin(x):
    """(cos x, sin x)."""
    return cos(x), sin(x)
