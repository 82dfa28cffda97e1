"""CSV and Parquet: the ``SimResult.to_pandas`` frame written by pandas.

CSV has no place for metadata, so its header names the unit of each column (``x [m]``, the
index ``t [s]``) and floats are written in full (shortest round-trip repr). Parquet keeps the
plain names and puts the units, and the provenance, in the file's metadata: pandas reads
``df.attrs`` back, and pyarrow sees a ``unit`` on each field.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ddmr.sim.results import SimResult

__all__ = ["write_csv", "write_parquet", "unit_header"]


def unit_header(name: str, unit: str) -> str:
    """A column title with its unit: ``x [m]``."""
    return f"{name} [{unit}]"


def write_csv(result: SimResult, path: Path, meta: dict[str, Any]) -> None:
    """One row per recorded sample, ``t [s]`` first, every float to full precision."""
    df = result.to_pandas()
    units = df.attrs["units"]
    df.columns = [unit_header(c, units[c]) for c in df.columns]
    df.index.name = unit_header("t", units["t"])
    df.to_csv(path)  # pandas writes the shortest repr that reads back to the same float


def write_parquet(result: SimResult, path: Path, meta: dict[str, Any]) -> None:
    """A Parquet table with the index ``t`` as a column; units in the pandas ``attrs`` and in
    each field's ``unit`` metadata; provenance in the schema metadata (``ddmr`` key, JSON)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = result.to_pandas()
    df.attrs["provenance"] = meta
    units = df.attrs["units"]
    table = pa.Table.from_pandas(df, preserve_index=True)
    schema = pa.schema([field.with_metadata({"unit": units.get(field.name, "")})
                        for field in table.schema],
                       metadata={**(table.schema.metadata or {}),
                                 b"ddmr": json.dumps(meta).encode()})
    pq.write_table(table.cast(schema), path)
