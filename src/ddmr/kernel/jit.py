"""The compile options of kernel code.

``kernel_function``: a building block (a law, the model, a step of the loop). Compiled on its
own and cached, inlined by LLVM into its callers (``forceinline``: the loop over fast mode's
lanes only vectorises once every call in it is inlined), with numpy's error model (a division
by zero gives inf or NaN, which the loop's divergence check reports by signal and time, rather
than an exception without either) and without numba's reference counting (building blocks
allocate nothing; a reference count would be an atomic operation per call, and a call to the
runtime, which stops the vectoriser). Plug-in laws should use it for their step functions.
"""

from __future__ import annotations

from ddmr.kernel import cache

cache.configure()  # before any compiled function is defined: every compiled module imports this

from numba import njit  # noqa: E402

__all__ = ["kernel_function"]

kernel_function = njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
