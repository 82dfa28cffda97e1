"""Control laws, one module each, and the declarations they carry (``declaration``).

``OUTER_LAWS`` and ``INNER_LAWS`` list the built-in laws by name; ``ddmr.config.registry``
adds plug-ins and names the pairings. Adding a built-in law is one module here and one line in
the tuple below.
"""

from __future__ import annotations

from ddmr.kernel.laws.declaration import Gain, InnerLaw, Memory, Output, OuterLaw

__all__ = ["Gain", "Memory", "Output", "OuterLaw", "InnerLaw", "builtin_outer_laws",
           "builtin_inner_laws", "surface_gains"]

_OUTER_MODULES = ("thesis_gftsm", "kanayama", "smc", "gftsm_any")
_INNER_MODULES = ("gftsmc_qr", "pid", "computed_torque", "smc", "tsmc", "ntsmc", "gft_exp",
                  "super_twisting", "backstepping")


def _load(package: str, names: tuple[str, ...]):
    from importlib import import_module

    return tuple(import_module(f"ddmr.kernel.laws.{package}.{n}").LAW for n in names)


def builtin_outer_laws() -> tuple[OuterLaw, ...]:
    """The built-in outer laws, in registry order (imports their modules)."""
    return _load("outer", _OUTER_MODULES)


def builtin_inner_laws() -> tuple[InnerLaw, ...]:
    """The built-in inner laws, in registry order (imports their modules)."""
    return _load("inner", _INNER_MODULES)


def surface_gains(prefix: str, x_unit: str, alpha: float = 5.0) -> tuple[Gain, ...]:
    """The six gains (α, β, η₁, η₂, ε, δ) of a GFT surface (eq 2.34) on an error x measured in
    ``x_unit``, named ``prefix.*``, with Table 5.3's defaults (α given)."""
    p = f"{prefix}." if prefix else ""
    return (
        Gain(f"{p}alpha", "1/s", alpha, "linear gain of the surface's far-field term",
             low=0.0, low_open=True, search=(0.5, 50.0), scale="log"),
        Gain(f"{p}beta", f"{x_unit}^(1-delta)/s", 1.0,
             "gain of the surface's near-field power term",
             low=0.0, low_open=True, search=(0.1, 10.0), scale="log"),
        Gain(f"{p}eta1", f"1/{x_unit}", 1.2, "steepness of the far-field logistic weight",
             low=0.0, low_open=True, search=(0.1, 10.0), scale="log"),
        Gain(f"{p}eta2", f"1/{x_unit}", 1.4, "steepness of the near-field logistic weight",
             low=0.0, low_open=True, search=(0.1, 10.0), scale="log"),
        Gain(f"{p}epsilon", x_unit, 1.0, "error magnitude where the two terms hand over",
             low=0.0, search=(0.01, 2.0), scale="log"),
        Gain(f"{p}delta", "1", 0.6, "exponent of the near-field power term",
             low=0.0, high=1.0, low_open=True, high_open=True, search=(0.2, 0.95)),
    )
