"""Read and write reference tables: CSV and OpenSim ``.mot``/``.sto``, into radians.

Two layers:

- :func:`read_table` parses a file into a :class:`Table` (column names, float rows, header
  key/values, the file line of every row) without interpreting it. OpenSim files carry a
  header block ending in ``endheader`` (``inDegrees=yes|no``, ``nRows``, ``nColumns``),
  then a tab-separated label line and whitespace-separated rows. CSV files may start with
  ``#`` lines holding the same ``key=value`` pairs (``# inDegrees=no``).
- :func:`load_motion` picks columns through a mapping (source column -> loco joint name),
  resolves the angle unit (declared by the file, by the caller, or detected), converts to
  radians, applies sign conventions and validates everything (missing columns, NaN,
  non-monotonic time, contradictory units) with errors that name file, column and line.

:meth:`Motion.resample` brings a motion onto a uniform grid (e.g. the 100 Hz control rate).
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from loco.data.validate import (
    ReferenceDataError,
    check_columns,
    check_finite,
    check_time,
    detect_degrees,
)
from loco.data.validate import (
    check_units as check_unit_consistency,
)

OPENSIM_SUFFIXES = (".mot", ".sto")


@dataclass
class Table:
    """A parsed file: ``data[row, col]`` for ``columns``; ``lines[row]`` = its file line."""

    path: Path
    columns: list[str]
    data: np.ndarray
    lines: np.ndarray
    header: dict[str, str] = field(default_factory=dict)

    @property
    def in_degrees(self) -> bool | None:
        """The file's own unit declaration (``inDegrees``), or None if it has none."""
        flag = self.header.get("indegrees")
        if flag is None:
            return None
        if flag.lower() in ("yes", "true", "1"):
            return True
        if flag.lower() in ("no", "false", "0"):
            return False
        raise ReferenceDataError(
            f"{self.path}: header inDegrees={flag!r}; write inDegrees=yes or inDegrees=no."
        )

    def column(self, name: str) -> np.ndarray:
        check_columns(self.path, self.columns, [name])
        return self.data[:, self.columns.index(name)]


def _header_pair(text: str, into: dict[str, str]) -> None:
    if "=" in text:
        key, _, value = text.partition("=")
        into[key.strip().lower()] = value.strip()


def _parse_rows(path: Path, columns: list[str], rows: list[tuple[int, list[str]]]) -> Table:
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise ReferenceDataError(f"{path}: duplicated column name(s) {dup}; rename them.")
    data = np.empty((len(rows), len(columns)))
    for i, (line, cells) in enumerate(rows):
        if len(cells) != len(columns):
            raise ReferenceDataError(
                f"{path}, line {line}: {len(cells)} values for {len(columns)} columns; "
                "every row needs one value per column label."
            )
        for j, cell in enumerate(cells):
            text = cell.strip()
            try:
                data[i, j] = float(text) if text else np.nan
            except ValueError:
                raise ReferenceDataError(
                    f"{path}, line {line}: column '{columns[j]}' holds {text!r}, not a number."
                ) from None
    lines = np.array([line for line, _ in rows], dtype=np.int64)
    return Table(path=path, columns=columns, data=data, lines=lines)


def _read_opensim(path: Path, text: list[str]) -> Table:
    header: dict[str, str] = {}
    end = next((i for i, s in enumerate(text) if s.strip().lower() == "endheader"), None)
    if end is None:
        raise ReferenceDataError(
            f"{path}: no 'endheader' line; an OpenSim .mot/.sto file needs a header block "
            "ending in 'endheader' (with inDegrees=yes|no), then the column labels."
        )
    for s in text[:end]:
        _header_pair(s, header)
    body = [(i + 1, s) for i, s in enumerate(text) if i > end and s.strip()]
    if not body:
        raise ReferenceDataError(f"{path}: no column labels after 'endheader'.")
    label_line = body[0][1]
    labels = label_line.split("\t") if "\t" in label_line else label_line.split()
    columns = [c.strip() for c in labels]
    rows = [(n, s.split()) for n, s in body[1:]]
    table = _parse_rows(path, columns, rows)
    table.header = header
    declared = header.get("nrows")
    if declared is not None and declared.isdigit() and int(declared) != len(rows):
        raise ReferenceDataError(
            f"{path}: header says nRows={declared} but the file has {len(rows)} data rows; "
            "the file may be truncated. Re-export it or correct nRows."
        )
    return table


def _read_csv(path: Path, text: list[str]) -> Table:
    header: dict[str, str] = {}
    start = 0
    while start < len(text) and (text[start].startswith("#") or not text[start].strip()):
        _header_pair(text[start].lstrip("#"), header)
        start += 1
    if start == len(text):
        raise ReferenceDataError(f"{path}: no column labels (the file is empty).")
    reader = csv.reader(text[start:])
    columns = [c.strip() for c in next(reader)]
    rows = [(start + 1 + k, cells) for k, cells in enumerate(reader, start=1) if cells]
    table = _parse_rows(path, columns, rows)
    table.header = header
    return table


def read_table(path: str | Path) -> Table:
    """Parse a CSV or OpenSim ``.mot``/``.sto`` file (chosen by suffix) into a :class:`Table`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"reference file {path} does not exist")
    text = path.read_text().splitlines()
    if path.suffix.lower() in OPENSIM_SUFFIXES:
        return _read_opensim(path, text)
    return _read_csv(path, text)


@dataclass
class Motion:
    """Named signals on a time grid: ``values[t, j]`` for ``names[j]``, angles in radians."""

    path: Path
    time: np.ndarray
    names: list[str]
    values: np.ndarray

    def column(self, name: str) -> np.ndarray:
        check_columns(self.path, self.names, [name])
        return self.values[:, self.names.index(name)]

    def resample(self, rate: float) -> Motion:
        """Linear interpolation onto ``t0, t0 + 1/rate, ...`` up to the last sample time."""
        n = int(np.floor((self.time[-1] - self.time[0]) * rate + 1e-9)) + 1
        time = self.time[0] + np.arange(n) / rate
        values = np.stack([np.interp(time, self.time, v) for v in self.values.T], axis=1)
        return Motion(self.path, time, list(self.names), values)


def load_motion(
    path: str | Path,
    mapping: Mapping[str, str] | Sequence[str],
    *,
    time_column: str = "time",
    rate: float | None = None,
    in_degrees: bool | None = None,
    linear: Sequence[str] = (),
    signs: Mapping[str, float] | None = None,
    check_units: bool = True,
) -> Motion:
    """Load, validate and convert the mapped columns of a reference file.

    Args:
        path: CSV, ``.mot`` or ``.sto`` file.
        mapping: source column -> loco name (a sequence means the names are the same).
        time_column: the time column (seconds). If the file has none, pass ``rate`` (Hz)
            and rows are taken as uniformly sampled from t = 0.
        rate: sample rate of a file without a time column.
        in_degrees: the angle unit, if the file does not declare it (``inDegrees``); a
            declaration contradicting the file's is an error. Undeclared: detected (degrees
            iff some angle exceeds 2*pi).
        linear: source columns that are not angles (metres, m/s): never unit-converted.
        signs: loco name -> factor applied after conversion (e.g. -1 to flip a convention).
        check_units: reject angles that contradict the declared unit (see validate.py).
    """
    table = read_table(path)
    if not isinstance(mapping, Mapping):
        mapping = {c: c for c in mapping}
    check_columns(table.path, table.columns, list(mapping))
    has_time = time_column in table.columns
    if has_time:
        time = table.column(time_column)
        check_finite(table.path, time_column, time, table.lines)
    elif rate is not None:
        time = np.arange(len(table.data)) / float(rate)
    else:
        raise ReferenceDataError(
            f"{table.path}: no '{time_column}' column; add a time column in seconds, or pass "
            "rate=<Hz> if the rows are uniformly sampled."
        )
    check_time(table.path, time, table.lines)
    raw = {src: table.column(src) for src in mapping}
    for src, values in raw.items():
        check_finite(table.path, src, values, table.lines)
    angles = {src: v for src, v in raw.items() if src not in linear}
    declared = table.in_degrees
    if declared is not None and in_degrees is not None and declared != in_degrees:
        raise ReferenceDataError(
            f"{table.path}: the header says inDegrees={'yes' if declared else 'no'} but "
            f"in_degrees={in_degrees} was passed; fix whichever is wrong."
        )
    degrees = declared if declared is not None else in_degrees
    if degrees is None:
        degrees = detect_degrees(angles)
    elif check_units:
        check_unit_consistency(table.path, angles, degrees, table.lines)
    values = np.stack(
        [np.deg2rad(raw[s]) if degrees and s in angles else raw[s] for s in mapping], axis=1
    )
    names = [mapping[s] for s in mapping]
    if signs:
        unknown = [n for n in signs if n not in names]
        if unknown:
            raise ValueError(f"signs name {unknown}, which are not among the loaded {names}")
        values = values * np.array([signs.get(n, 1.0) for n in names])
    return Motion(table.path, time.copy(), names, values)


def write_opensim(
    path: str | Path,
    time: np.ndarray,
    columns: Mapping[str, np.ndarray],
    *,
    in_degrees: bool = False,
    header: Mapping[str, object] | None = None,
) -> None:
    """Write an OpenSim ``.mot``/``.sto`` file (``time`` first, tab-separated)."""
    path = Path(path)
    lines = [path.stem, "version=1", f"nRows={len(time)}", f"nColumns={len(columns) + 1}"]
    lines.append(f"inDegrees={'yes' if in_degrees else 'no'}")
    lines += [f"{k}={v}" for k, v in (header or {}).items()]
    lines += ["endheader", "\t".join(["time", *columns])]
    data = np.column_stack([time, *columns.values()])
    lines += ["\t".join(f"{x:.8f}" for x in row) for row in data]
    path.write_text("\n".join(lines) + "\n")


def write_csv(
    path: str | Path,
    time: np.ndarray,
    columns: Mapping[str, np.ndarray],
    *,
    in_degrees: bool = False,
    header: Mapping[str, object] | None = None,
) -> None:
    """Write a CSV with ``# key=value`` header lines (``inDegrees`` first), ``time`` first."""
    path = Path(path)
    lines = [f"# inDegrees={'yes' if in_degrees else 'no'}"]
    lines += [f"# {k}={v}" for k, v in (header or {}).items()]
    lines.append(",".join(["time", *columns]))
    data = np.column_stack([time, *columns.values()])
    lines += [",".join(f"{x:.8f}" for x in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
