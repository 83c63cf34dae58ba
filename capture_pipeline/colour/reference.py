"""A chart's own measured reference values: CGATS.17 text (as spectrophotometer software writes
it) or CSV, with XYZ or CIELAB (D50) per patch, listed in ColorChecker order (dark skin first,
row by row).

XYZ given on a 0-100 scale is divided by 100 (white Y = 1, the convention of
``simulation.reference_xyz``); CIELAB is converted with the D50 white.

References
----------
ANSI CGATS.17-2009. Graphic technology - Exchange format for colour and process control data
using XML or ASCII text.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["read_reference"]

_FIELDS = {"xyz": ("XYZ_X", "XYZ_Y", "XYZ_Z"), "lab": ("LAB_L", "LAB_A", "LAB_B")}
_CSV_FIELDS = {"xyz": ("X", "Y", "Z"), "lab": ("L", "a", "b")}


def _to_xyz(values: np.ndarray, kind: str, path: Path) -> np.ndarray:
    import colour

    if values.shape != (24, 3):
        raise ValueError(f"{path}: {values.shape[0]} patches; a ColorChecker Classic has 24")
    if kind == "lab":
        return colour.Lab_to_XYZ(values, np.array([0.3457, 0.3585]))
    return values / 100.0 if values[:, 1].max() > 2.0 else values


def _read_cgats(path: Path, lines: list[str]) -> np.ndarray:
    try:
        start, end = lines.index("BEGIN_DATA_FORMAT"), lines.index("END_DATA_FORMAT")
        data_start, data_end = lines.index("BEGIN_DATA"), lines.index("END_DATA")
    except ValueError:
        raise ValueError(f"{path}: a CGATS file needs BEGIN_DATA_FORMAT ... END_DATA") from None
    fields = " ".join(lines[start + 1:end]).split()
    rows = [line.split() for line in lines[data_start + 1:data_end] if line]
    for kind, names in _FIELDS.items():
        if all(n in fields for n in names):
            columns = [fields.index(n) for n in names]
            values = np.array([[float(row[c]) for c in columns] for row in rows])
            return _to_xyz(values, kind, path)
    raise ValueError(f"{path}: CGATS fields {fields} have neither XYZ_X/Y/Z nor LAB_L/A/B")


def _read_csv(path: Path, text: str) -> np.ndarray:
    rows = list(csv.DictReader(text.splitlines()))
    header = rows[0].keys() if rows else []
    for kind, names in _CSV_FIELDS.items():
        if all(n in header for n in names):
            values = np.array([[float(row[n]) for n in names] for row in rows])
            return _to_xyz(values, kind, path)
    raise ValueError(f"{path}: CSV needs columns X,Y,Z or L,a,b (found {list(header)})")


def read_reference(path) -> np.ndarray:
    """(24, 3) reference XYZ (D50, white Y = 1) from a CGATS or CSV file.

    Raises
    ------
    ValueError
        A missing file, unknown fields, a count other than 24 or a non-number (names the file).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such reference file")
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = [line.strip() for line in text.splitlines()]
    try:
        if "BEGIN_DATA" in lines:
            return _read_cgats(path, lines)
        return _read_csv(path, text)
    except (IndexError, KeyError) as error:
        raise ValueError(f"{path}: malformed reference table ({error})") from None
    except ValueError as error:
        if str(path) in str(error):
            raise
        raise ValueError(f"{path}: {error}") from None
