"""The table reader's fast path (datasets/csvio.py: plain rows parsed by numpy's C reader, what an hour of
IMU at 200 Hz takes ~1 s instead of ~3 s with) reads what the checked path reads, value for value and line
for line, and leaves every other line to the checked path: its errors name the same file, line and field,
in a later chunk too."""

from __future__ import annotations

import numpy as np
import pytest

from previo.datasets import DatasetError, csvio, read_euroc_imu
from previo.datasets.imu import EUROC_IMU_FIELDS

FIELDS = ["timestamp", "a", "b"]


def _read(path, fields=FIELDS, checked=False, monkeypatch=None, rows=None, optional_from=None):
    if checked:
        monkeypatch.setattr(csvio, "_parse_plain", lambda lines, ncol: None)  # every line by the checked path
    chunks = list(csvio.row_chunks(path, fields, optional_from, rows=rows))
    return tuple(np.concatenate(c) for c in zip(*chunks))


def _same(a, b) -> bool:
    return all(x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


TEXTS = {
    "plain, hash header": "#t,a,b\n1,0.1,2e-3\n2,-0.0,1.7976931348623157e308\n3,.5,5.\n",
    "header without hash, signs, spaces": "t,a,b\n +1 , 2 ,3\n-4,+5.25,-6E+02\n5,1e-320,0.30000000000000004\n",
    "CRLF, tabs, no final newline": "#t,a,b\r\n1,\t2,3\r\n2,3,4\r\n3,4,5",
    "blank and comment lines inside": "# a\n\n#t,a,b\n1,2,3\n\n  \n# note\n2,3,4\n   3,4,5   \n",
    "nan in an optional column": "#t,a,b\n1,2,nan\n2,3,\n3,4,5\n",
}


@pytest.mark.parametrize("name", list(TEXTS))
@pytest.mark.parametrize("rows", [1, 2, 1000])
def test_the_fast_path_reads_what_the_checked_path_reads(tmp_path, monkeypatch, name, rows):
    path = tmp_path / "t.csv"
    path.write_bytes(TEXTS[name].encode())
    optional = 2 if name.startswith("nan") else None
    fast = _read(path, rows=rows, optional_from=optional)
    checked = _read(path, checked=True, monkeypatch=monkeypatch, rows=rows, optional_from=optional)
    assert _same(fast, checked) and len(fast[0]) == 3, (fast, checked)


def test_a_real_imu_file_by_both_paths(shared_data, monkeypatch):
    """Every chunk of a real file is plain: all of it is read by the fast path."""
    path = shared_data / "euroc/V1_01_easy/mav0/imu0/data.csv"
    plain, results = csvio._parse_plain, []
    monkeypatch.setattr(csvio, "_parse_plain", lambda lines, ncol: results.append(plain(lines, ncol)) or results[-1])
    fast = _read(path, EUROC_IMU_FIELDS, rows=5000)
    assert len(fast[0]) > 20_000 and len(results) > 4 and all(r is not None for r in results)
    checked = _read(path, EUROC_IMU_FIELDS, checked=True, monkeypatch=monkeypatch, rows=5000)
    assert _same(fast, checked)


def _imu_file(tmp_path, n=40, edit=None):
    rows = [f"{1000 + k * 5_000_000},0.01,-0.02,0.03,0.1,0.2,9.8" for k in range(n)]
    if edit is not None:
        edit(rows)
    path = tmp_path / "imu.csv"
    path.write_text("#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("k, cell, bad, message, field", [
    (30, 2, "nan", "not finite", "w_y"), (31, 5, "", "not a number", "a_y"), (32, 4, "x", "not a number", "a_x"),
    (33, 0, "12.5", "must be an integer", "timestamp"), (34, 0, "9" * 20, "int64 ns range", "timestamp"),
    (35, 6, "inf", "not finite", "a_z"), (36, None, None, "truncated line", "a_z"),
])
def test_a_bad_row_in_a_later_chunk_is_named_with_its_line(tmp_path, monkeypatch, k, cell, bad, message, field):
    """Chunks of 8 lines: the bad row (file line k + 2) is in the fifth; the error is the whole read's."""
    def edit(rows):
        cells = rows[k].split(",")
        if cell is None:
            cells = cells[:-1]
        else:
            cells[cell] = bad
        rows[k] = ",".join(cells)

    path = _imu_file(tmp_path, edit=edit)
    with pytest.raises(DatasetError, match=message) as whole:
        read_euroc_imu(path)
    monkeypatch.setattr(csvio, "CHUNK_ROWS", 8)
    with pytest.raises(DatasetError) as chunked:
        read_euroc_imu(path)
    assert str(chunked.value) == str(whole.value) and whole.value.line == k + 2 and whole.value.field == field


def test_a_stamp_going_back_in_a_later_chunk_is_named_with_its_line(tmp_path, monkeypatch):
    def edit(rows):
        rows[30], rows[31] = rows[31], rows[30]

    path = _imu_file(tmp_path, edit=edit)
    monkeypatch.setattr(csvio, "CHUNK_ROWS", 8)
    with pytest.raises(DatasetError, match="non-monotonic") as e:
        read_euroc_imu(path)
    assert e.value.line == 33 and e.value.field == "timestamp"


def test_bytes_that_are_not_utf8_are_named_with_their_line(tmp_path, monkeypatch):
    path = _imu_file(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines[25] = lines[25][:10] + b"\xff\xfe" + lines[25][10:]
    path.write_bytes(b"\n".join(lines))
    monkeypatch.setattr(csvio, "CHUNK_ROWS", 8)
    with pytest.raises(DatasetError, match="not UTF-8 text") as e:
        read_euroc_imu(path)
    assert e.value.line == 26
