"""Strict CSV tables: an int64 nanosecond timestamp column followed by float columns.

`read_table` reports truncated lines, non-numbers and NaN/inf with file, line and field (plain rows are
parsed by numpy's C reader, anything else by the checked parser: docs/datasets.md); `write_table` writes
floats as the shortest text that reads back bit for bit."""

from __future__ import annotations

import math
import os
import warnings
from contextlib import contextmanager
from itertools import islice

import numpy as np

from previo.datasets.errors import DatasetError, short_repr

_BARS = {"on": True}  # progress_bars() turns the read / write progress bars off (`previo run --quiet`)


@contextmanager
def progress_bars(on: bool):
    """Within the block, the progress bars of read_table / write_table are shown only if `on`."""
    before = _BARS["on"]
    _BARS["on"] = on
    try:
        yield
    finally:
        _BARS["on"] = before


class _NoBar:
    """What a disabled tqdm bar does: iterates its iterable, ignores updates."""

    def __init__(self, iterable=None):
        self._iterable = () if iterable is None else iterable

    def __iter__(self):
        return iter(self._iterable)

    def update(self, n: float = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(iterable=None, disable: bool = False, **kwargs):
    """tqdm(iterable, **kwargs), or a stand-in when disabled: tqdm is imported only for a bar that is shown
    (its import is ~20 ms of the CPU of a `previo run --quiet`, docs/measurements/frontend_speed.md)."""
    if disable:
        return _NoBar(iterable)
    from tqdm import tqdm

    return tqdm(iterable, **kwargs)


CHUNK_ROWS = 200_000  # lines parsed at a time: bounded memory on hour-long streams
WRITE_ROWS = 20_000  # rows formatted at a time (~17 MB of text for 17 columns)
PROGRESS_BYTES = 50_000_000  # files larger than this show a progress bar (stderr) while read or written


def open_text(path, newline=None):
    """The file opened as UTF-8 text; DatasetError naming it if it is missing, a directory or unreadable."""
    try:
        return open(path, encoding="utf-8", newline=newline)  # the caller closes it
    except FileNotFoundError:
        raise DatasetError(path, "file not found") from None
    except IsADirectoryError:
        raise DatasetError(path, "is a directory, not a file") from None
    except PermissionError:
        raise DatasetError(path, "permission denied") from None


def not_text(path, line: int | None = None) -> DatasetError:
    """The error for a file that is not UTF-8 text (random bytes, a binary file given by mistake)."""
    return DatasetError(path, "not UTF-8 text (a binary or corrupted file?)", line=line)


def read_text(path) -> str:
    """The whole file as text; DatasetError naming the file if it cannot be read as text."""
    with open_text(path) as f:
        try:
            return f.read()
        except UnicodeDecodeError:
            raise not_text(path) from None


def _line_chunks(path, rows: int):
    """Yields (number of the first line, lines as read) of the file, `rows` lines at a time."""
    with open_text(path) as f:
        first = 1
        try:
            while lines := list(islice(f, rows)):
                yield first, lines
                first += len(lines)
        except UnicodeDecodeError:
            raise not_text(path, _undecodable_line(path)) from None


def _undecodable_line(path) -> int | None:
    """The number of the first line of the file that is not UTF-8."""
    with open(path, "rb") as f:
        for i, ln in enumerate(f, start=1):
            try:
                ln.decode("utf-8")
            except UnicodeDecodeError:
                return i
    return None


def row_chunks(path, fields: list[str], optional_from: int | None = None, progress=None, rows: int | None = None):
    """Yields the rows of a table as read_table reads them (same checks and messages), `rows` (default
    CHUNK_ROWS) lines at a time: (t_ns int64 (n,), values float (n, k), line numbers (n,)); progress(characters)
    after each."""
    header = True  # the first data line may be a header without '#'
    for first, raw in _line_chunks(path, rows or CHUNK_ROWS):
        if progress is not None:
            progress(sum(map(len, raw)))
        if header:
            k = 0
            while k < len(raw) and (not raw[k].strip() or raw[k].lstrip().startswith("#")):
                k += 1
            if k == len(raw):
                continue
            header = False
            k += not _is_int(raw[k].split(",")[0])
            raw, first = raw[k:], first + k
        plain = _parse_plain(raw, len(fields))
        if plain is not None:
            yield plain[0], plain[1], np.arange(first, first + len(raw))
            continue
        numbers = [i for i, ln in enumerate(raw, start=first) if ln.strip() and not ln.lstrip().startswith("#")]
        if numbers:
            lines = [raw[i - first].strip() for i in numbers]
            t, v = _parse_rows(path, fields, numbers, lines, optional_from)
            yield t, v, np.asarray(numbers)


def read_table(path, fields: list[str], optional_from: int | None = None, allow_empty: bool = False):
    """Reads rows `t_ns, f1, ..., fk` (fields names all k+1 columns, the first the timestamp).

    Returns (t_ns int64 (N,), values float (N, k), line numbers (N,)). Columns from index
    `optional_from` on may be empty strings (read as NaN, not an error); all others must be finite numbers.
    A header line starting with '#' is skipped; a first line that is not numeric is treated as a header too.
    """
    total = os.path.getsize(path) if os.path.exists(path) else 0
    bar = progress_bar(total=total, unit="B", unit_scale=True, desc=f"reading {os.path.basename(os.fspath(path))}",
                       disable=total < PROGRESS_BYTES or not _BARS["on"], leave=False)
    chunks = list(row_chunks(path, fields, optional_from, bar.update))
    bar.close()
    if not chunks:
        if allow_empty:
            return np.zeros(0, np.int64), np.zeros((0, len(fields) - 1)), np.zeros(0, int)
        raise DatasetError(path, "no data rows")
    return tuple(np.concatenate(c) for c in zip(*chunks))


def _parse_plain(lines: list[str], ncol: int):
    """(t_ns, values) of lines that are all plain rows (ncol cells each: an integer, then finite numbers),
    parsed by numpy's C reader; None for anything else (blank, comment or bad lines, empty cells, NaN),
    which _parse_rows then reads and checks. What this accepts, _parse_rows reads to the same values."""
    if not lines:
        return None
    dtype = np.dtype([("t", np.int64), ("v", np.float64, (ncol - 1,))])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # e.g. numpy's deprecation of '1.0' read as an integer
            rows = np.loadtxt(lines, delimiter=",", comments=None, dtype=dtype, ndmin=1)
    except Exception:  # noqa: BLE001 - any text numpy refuses goes to the checked reader, which names it
        return None
    values = np.ascontiguousarray(rows["v"]).reshape(len(rows), ncol - 1)
    if len(rows) != len(lines) or not np.isfinite(values).all():  # blank lines are skipped by loadtxt
        return None
    return rows["t"].copy(), values


def _parse_rows(path, fields, numbers, lines, optional_from):
    ncol = len(fields)
    counts = np.fromiter((ln.count(",") for ln in lines), dtype=np.int64, count=len(lines)) + 1
    if np.any(counts != ncol):
        i = int(np.argmax(counts != ncol))
        n = int(counts[i])
        raise DatasetError(
            path, f"expected {ncol} comma-separated values ({', '.join(fields)}), found {n}"
            + (" (truncated line)" if n < ncol else ""), line=numbers[i], field=fields[n] if n < ncol else None)
    parts = [ln.split(",", 1) for ln in lines]
    stamps = [p[0].strip() for p in parts]
    try:
        t = np.array(stamps, dtype=np.int64)
    except (ValueError, OverflowError):
        for num, s in zip(numbers, stamps):
            if not _is_int(s):
                raise DatasetError(path, f"timestamp must be an integer [ns], got '{short_repr(s)[1:-1]}'", line=num,
                                   field=fields[0]) from None
            if not -(2**63) <= int(s) < 2**63:
                raise DatasetError(path, f"timestamp '{short_repr(s)[1:-1]}' is out of the int64 ns range", line=num,
                                   field=fields[0]) from None
        raise
    # fast path: one numpy parse of all value cells, empty cells as nan; any problem -> the checks below
    body = "," + ",".join(p[1] for p in parts) + ","
    body = body.replace(",,", ",nan,").replace(",,", ",nan,")[1:-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            flat = np.fromstring(body, sep=",") if body else np.zeros(0)
        except ValueError:  # unparsable text: located below
            flat = np.zeros(0)
    if flat.size == len(lines) * (ncol - 1):
        vals = flat.reshape(len(lines), ncol - 1)
        required = slice(0, ncol - 1 if optional_from is None else optional_from - 1)
        if np.all(np.isfinite(vals[:, required])) and not ("inf" in body.lower()):
            return t, vals
    cells = np.array([[c for c in p[1].split(",")] for p in parts], dtype=object)
    vals = np.empty(cells.shape)
    for j in range(ncol - 1):
        col = np.char.strip(cells[:, j].astype(str))
        optional = optional_from is not None and j + 1 >= optional_from
        if optional:
            col = np.where(col == "", "nan", col)
        try:
            vals[:, j] = col.astype(float)
        except ValueError:
            for num, s in zip(numbers, col):
                try:
                    float(s)
                except ValueError:
                    raise DatasetError(path, f"not a number: {short_repr(s)}", line=num, field=fields[j + 1]) from None
        bad = ~np.isfinite(vals[:, j]) & ~(optional & (col == "nan"))
        if bad.any():
            i = int(np.argmax(bad))
            raise DatasetError(path, f"value is not finite: '{col[i]}'", line=numbers[i], field=fields[j + 1])
    return t, vals


def _is_int(s: str) -> bool:
    s = s.strip()
    return s.lstrip("-").isdigit()


def write_table(path, header: str, t_ns: np.ndarray, values: np.ndarray, blank_nan: bool = False,
                int_cols: tuple = ()) -> None:
    """Writes `#header` then rows `t_ns,v1,...` with exact float text (Python's shortest round-trip repr;
    columns int_cols of values as integers); NaN becomes an empty cell if blank_nan."""
    os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
    t_ns = np.asarray(t_ns, dtype=np.int64)
    values = np.asarray(values, dtype=float)
    values = values.reshape(len(t_ns), values.shape[-1] if values.ndim == 2 else -1)  # -1: ambiguous with 0 rows
    rows = range(0, len(t_ns), WRITE_ROWS)
    big = len(t_ns) * (values.shape[1] + 1) * 18 > PROGRESS_BYTES  # ~18 characters a cell
    with open(path, "w", encoding="utf-8") as f:
        f.write("#" + header + "\n")
        for r0 in progress_bar(rows, desc=f"writing {os.path.basename(os.fspath(path))}", unit="chunk",
                               disable=not (big and _BARS["on"]), leave=False):
            f.writelines(_format_rows(t_ns[r0:r0 + WRITE_ROWS], values[r0:r0 + WRITE_ROWS], blank_nan, int_cols))


def _format_rows(t_ns, values, blank_nan, int_cols):
    cols = [list(map(str, t_ns.tolist()))]
    for c in range(values.shape[1]):
        v = values[:, c]
        text = list(map(str, v.astype(np.int64).tolist())) if c in int_cols and np.isfinite(v).all() else (
            [str(int(x)) if not math.isnan(x) else "nan" for x in v.tolist()] if c in int_cols
            else list(map(repr, v.tolist())))
        if blank_nan and np.isnan(v).any():
            text = ["" if math.isnan(x) else s for x, s in zip(v.tolist(), text)]
        cols.append(text)
    return [",".join(row) + "\n" for row in zip(*cols)]
