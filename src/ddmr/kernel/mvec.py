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

``libm_atan`` is libm's atan with a 4-lane variant calling it once per lane, so that a loop
calling it still vectorises; its values are libm's (the baseline laws') on every path.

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

__all__ = ["WIDTH", "BACKEND", "exp", "log", "tanh", "pow", "cos", "sin", "cos_sin", "libm_atan",
           "PACKED", "LANEWISE", "each_exp", "each_log", "each_tanh", "each_pow", "VectorMath"]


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


def _keep(module, fn) -> None:
    """List ``fn`` in ``llvm.compiler.used``: nothing calls the 4-lane variant before the
    vectoriser does, and without this LLVM drops it first (and with it the vectorisation)."""
    from llvmlite import ir

    ptr = ir.IntType(8).as_pointer()
    old = module.globals.pop("llvm.compiler.used", None)
    module.scope._useset.discard("llvm.compiler.used")
    items = (list(old.initializer.constant) if old is not None else []) + [fn.bitcast(ptr)]
    used = ir.GlobalVariable(module, ir.ArrayType(ptr, len(items)), "llvm.compiler.used")
    used.linkage = "appending"
    used.section = "llvm.metadata"
    used.initializer = ir.Constant(ir.ArrayType(ptr, len(items)), items)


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
    _keep(module, vector_fn)
    fn = ir.Function(module, ir.FunctionType(dty, [dty]), scalar_name)
    fn.linkage = "linkonce_odr"
    _set_attributes(fn, f"_ZGV_LLVM_N4v_{scalar_name}({vector_name})")
    builder = ir.IRBuilder(fn.append_basic_block())
    builder.ret(builder.call(libm, [fn.args[0]]))
    return fn


def _scalar_intrinsic(make_wrapper, name: str, n_args: int):
    """An intrinsic calling the wrapper function ``make_wrapper`` defines for ``name``."""
    from numba.core import types
    from numba.extending import intrinsic

    def codegen(context, builder, signature, args):
        return builder.call(make_wrapper(builder.module, name, n_args), args)

    if n_args == 2:
        def typer2(typingctx, x, y):
            return types.float64(types.float64, types.float64), codegen
        return intrinsic(typer2)

    def typer1(typingctx, x):
        return types.float64(types.float64), codegen
    return intrinsic(typer1)


def _libm_exp(x: float) -> float:
    return math.exp(x)


def _libm_tanh(x: float) -> float:
    return math.tanh(x)


def _libm_cos(x: float) -> float:
    return math.cos(x)


def _libm_sin(x: float) -> float:
    return math.sin(x)


def _libm_log(x: float) -> float:
    """log x with log 0 = −inf and NaN below 0 (libmvec's convention) instead of an error."""
    return math.log(x) if x > 0.0 else (-math.inf if x == 0.0 else math.nan)


def _libm_pow(x: float, y: float) -> float:
    return x ** y


_OPTIONS = {"forceinline": True, "error_model": "numpy", "_nrt": False}
# name -> (libm function used in pure Python and without libmvec, number of arguments)
_FUNCTIONS = {"exp": (_libm_exp, 1), "log": (_libm_log, 1), "tanh": (_libm_tanh, 1),
              "pow": (_libm_pow, 2), "cos": (_libm_cos, 1), "sin": (_libm_sin, 1)}


def _function(name: str):
    """``mvec.<name>``: libm's function when called from Python; in compiled code libmvec's
    lane 0 (module docstring), or libm's where libmvec is missing."""
    from numba.extending import overload

    libm, n_args = _FUNCTIONS[name]
    compiled = njit(**_OPTIONS)(libm)
    target = _scalar_intrinsic(_lane0_wrapper, name, n_args) if WIDTH > 1 else compiled

    if n_args == 1:
        def python(x):
            return libm(x)

        @overload(python, jit_options=_OPTIONS)
        def _one(x):
            return lambda x: target(x)
    else:
        def python(x, y):
            return libm(x, y)

        @overload(python, jit_options=_OPTIONS)
        def _two(x, y):
            return lambda x, y: target(x, y)
    python.__name__ = python.__qualname__ = name
    python.__doc__ = f"{name} (libmvec in compiled code, libm in Python)"
    return python


exp = _function("exp")
log = _function("log")
tanh = _function("tanh")
pow = _function("pow")  # noqa: A001 - libmvec's name
cos = _function("cos")
sin = _function("sin")


def libm_atan(x: float) -> float:
    """libm's arctan, also in compiled code, where a loop calling it still vectorises."""
    return math.atan(x)


def _register_libm_atan():
    from numba.extending import overload

    target = _scalar_intrinsic(lambda module, name, n: _libm_wrapper(module, name), "atan", 1)

    @overload(libm_atan, jit_options=_OPTIONS)
    def _atan(x):
        return lambda x: target(x)


_register_libm_atan()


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
    from numba.extending import NativeValue, models, register_model, typeof_impl, unbox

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

    @unbox(VectorMathType)
    def _unbox(typ, obj, c):  # a marker: its type is all it carries
        return NativeValue(c.context.get_constant_null(typ))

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
    compiled_scalar = scalar  # an overloaded function: compiled code calls its overload

    if n_args == 1:
        def stub(vm, values):
            return tuple(scalar(v) for v in values)
    else:
        def stub(vm, bases, exponents):
            return tuple(scalar(b, e) for b, e in zip(bases, exponents))
    stub.__name__ = stub.__qualname__ = f"each_{name}"
    stub.__doc__ = f"{name} of every value (packed per module docstring; libm in Python)"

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
        namespace = {"call": compiled_scalar}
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
