"""netCDF-4 by xarray (through h5netcdf, which needs only h5py).

One dimension ``t`` [s]; every other trace a float64 variable on it with a ``units``
attribute; the provenance and status as global attributes. ``xarray.open_dataset`` reads it
back as the Dataset ``to_xarray`` builds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ddmr.sim.results import SimResult

__all__ = ["to_xarray", "write_netcdf"]


def _attr(value: Any) -> Any:
    """A netCDF attribute value: no None and no bool (netCDF has neither)."""
    if isinstance(value, bool):
        return int(value)
    return value


def to_xarray(result: SimResult, meta: dict[str, Any] | None = None):
    """The traces as an ``xarray.Dataset`` on the coordinate ``t`` [s], units in each
    variable's ``units`` attribute, ``meta`` (provenance) as the global attributes."""
    import xarray as xr

    units = result.signal_units()
    t = np.asarray(result.t, dtype=np.float64)
    data = {name: ("t", np.asarray(result.signal(name), dtype=np.float64), {"units": unit})
            for name, unit in units.items() if name != "t"}
    attrs = {k: _attr(v) for k, v in (meta or {"scenario": result.scenario.name}).items()
             if v is not None}
    return xr.Dataset(data, coords={"t": ("t", t, {"units": units["t"],
                                                   "long_name": "time"})}, attrs=attrs)


def write_netcdf(result: SimResult, path: Path, meta: dict[str, Any]) -> None:
    """``to_xarray(result, meta)`` written as netCDF-4."""
    to_xarray(result, meta).to_netcdf(path, engine="h5netcdf")
