"""The compiled layer: model, control laws, the sampled-data loop and its numerics.

Everything numba compiles lives here, and only here, so that numba's on-disk cache can be keyed
on this package's sources alone (``ddmr.kernel.cache``). Nothing in this package imports from the
rest of ddmr except ``ddmr.errors``.
"""
