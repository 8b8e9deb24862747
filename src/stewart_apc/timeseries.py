"""Writing time series: CSV by default, Parquet when the file name asks for it."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from stewart_apc.errors import InputError

POSE_COLUMNS = ("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")
WRENCH_COLUMNS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm")


def write_columns(columns: dict[str, np.ndarray], path: str | Path) -> Path:
    """Write equal-length named columns to ``path`` (``.csv`` or ``.parquet``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise InputError("out", str(path), "must end in .csv or .parquet")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InputError(
                "out", str(path), "Parquet needs pyarrow: pip install 'stewart-apc[parquet]'"
            ) from None
        pq.write_table(pa.table({k: np.asarray(v) for k, v in columns.items()}), path)
        return path
    names = list(columns)
    rows = zip(*(np.asarray(columns[k]).tolist() for k in names), strict=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        writer.writerows(rows)
    return path


def read_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read what :func:`write_columns` wrote; numeric columns come back as floats."""
    path = Path(path)
    if not path.is_file():
        raise InputError("log", str(path), "no such file")
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        return {name: table[name].to_numpy() for name in table.column_names}
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        try:
            names = next(reader)
        except StopIteration:
            raise InputError("log", str(path), "is empty") from None
        rows = list(reader)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        values = [row[j] for row in rows if len(row) == len(names)]
        try:
            out[name] = np.array(values, dtype=float)
        except ValueError:
            out[name] = np.array(values)
    return out
