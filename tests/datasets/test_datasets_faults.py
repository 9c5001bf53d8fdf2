"""Faults a user hits with corrupted or mistaken inputs (docs/datasets.md, Errors): each gives one message
naming the file (and line and field where there is one), never a traceback, and costs memory and time
bounded by the input's size."""

from __future__ import annotations

import shutil
import time
import tracemalloc

import numpy as np
import pytest
from previo.cli import main
from previo.datasets import (
    DatasetError,
    load_euroc,
    load_rosbag,
    load_track_file,
    read_camera_yaml,
    read_euroc_imu,
    read_imu_yaml,
    read_tracks,
    read_tum,
    write_rosbag,
)
from previo.sim import scenario, simulate

IMU_HEADER = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n"
ROW = "0.01,-0.02,0.03,0.1,0.2,9.8"
TRACKS = "eqvio/V1_01_easy_first30s_tracks.csv"


def _imu(path, stamps):
    path.write_text(IMU_HEADER + "".join(f"{t},{ROW}\n" for t in stamps))
    return path


def _cli_error(argv, capsys) -> str:
    """stderr of a `previo` command that must fail with one error line and no traceback."""
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


def _euroc_copy(shared_data, tmp_path):
    dst = tmp_path / "ds"
    shutil.copytree(shared_data / "euroc/V1_01_easy", dst)
    return dst / "mav0"


# -- huge stamps: OverflowError before --------------------------------------------------------------------

def test_huge_stamps_name_file_line_and_field(tmp_path, shared_data):
    p = _imu(tmp_path / "imu.csv", [1000, 5_000_001_000, "9" * 30])
    with pytest.raises(DatasetError, match="out of the int64 ns range") as e:
        read_euroc_imu(p)
    assert (e.value.line, e.value.field) == (4, "timestamp")
    tum = tmp_path / "t.txt"
    for stamp in ("1e300", "9" * 30 + ".5"):
        tum.write_text(f"1.0 0 0 0 0 0 0 1\n{stamp} 0 0 0 0 0 0 1\n")
        with pytest.raises(DatasetError, match="out of range") as e:
            read_tum(tum)
        assert (e.value.line, e.value.field) == (2, "timestamp")
    lines = (shared_data / TRACKS).read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("imu,"))
    row = lines[k].split(",")
    row[1] = "1e300"
    eq = tmp_path / "eq.csv"
    eq.write_text("\n".join(lines[:k] + [",".join(row)] + lines[k + 1:]) + "\n")
    with pytest.raises(DatasetError, match="out of range") as e:
        load_track_file(eq)
    assert (e.value.line, e.value.field) == (k + 1, "t_abs")


# -- a directory, random bytes or a binary where a file is expected ---------------------------------------

def test_directory_instead_of_a_file(shared_data, tmp_path, capsys):
    mav0 = _euroc_copy(shared_data, tmp_path)
    (mav0 / "imu0/data.csv").unlink()
    (mav0 / "imu0/data.csv").mkdir()
    with pytest.raises(DatasetError, match="is a directory") as e:
        load_euroc(mav0.parent)
    assert e.value.path.endswith("imu0/data.csv")
    d = tmp_path / "adir"
    d.mkdir()
    tracks = str(shared_data / TRACKS)
    err = _cli_error(["run", tracks, "--out", str(tmp_path / "r1"), "--config", str(d)], capsys)
    assert f"config file {d} is a directory" in err
    err = _cli_error(["run", tracks, "--out", str(tmp_path / "r2"), "--imu-yaml", str(d)], capsys)
    assert f"{d}: is a directory" in err


@pytest.mark.parametrize("name", ["imu0/data.csv", "imu0/sensor.yaml", "cam0/sensor.yaml", "cam0/data.csv"])
def test_random_bytes(shared_data, tmp_path, name):
    mav0 = _euroc_copy(shared_data, tmp_path)
    (mav0 / name).write_bytes(np.random.default_rng(0).bytes(4000))
    with pytest.raises(DatasetError) as e:
        load_euroc(mav0.parent)
    assert e.value.path.endswith(name) and "not UTF-8 text" in str(e.value)


def test_random_bytes_in_a_config_a_tum_file_and_a_track_file(shared_data, tmp_path, capsys):
    junk = tmp_path / "junk"
    junk.write_bytes(b"row_type," + np.random.default_rng(1).bytes(4000))
    err = _cli_error(["run", str(shared_data / TRACKS), "--out", str(tmp_path / "r"), "--config", str(junk)], capsys)
    assert f"config file {junk} cannot be read as text" in err
    with pytest.raises(DatasetError, match="not UTF-8 text"):
        read_tum(junk)
    with pytest.raises(DatasetError, match="not UTF-8 text|not a CSV line"):
        load_track_file(junk)


def test_corrupt_bag_chunk(tmp_path):
    bag = tmp_path / "s.bag"
    write_rosbag(simulate(scenario("pure-rotation", duration=1.0)), bag)
    raw = bytearray(bag.read_bytes())
    mid = len(raw) // 2
    raw[mid:mid + 2000] = np.random.default_rng(2).bytes(2000)
    bag.write_bytes(bytes(raw))
    with pytest.raises(DatasetError) as e:
        load_rosbag(bag)
    assert e.value.path == str(bag)


# -- sensor.yaml fields ------------------------------------------------------------------------------------

def _camera_yaml(shared_data, tmp_path, old, new):
    src = (shared_data / "euroc/V1_01_easy/mav0/cam0/sensor.yaml").read_text()
    assert old in src
    p = tmp_path / "cam.yaml"
    p.write_text(src.replace(old, new))
    return p


@pytest.mark.parametrize("old, new, message", [
    ("intrinsics: [458.654", "intrinsics: [0.0", "fx, fy > 0"),
    ("resolution: [752, 480]", "resolution: [0, 0]", "resolution must be two positive integers"),
    ("rows: 4", "rows: 3", "expected a 4x4 transform"),
    ("rate_hz: 20", "rate_hz: fast", "expected a positive rate in Hz, got 'fast'"),
])
def test_camera_yaml_values(shared_data, tmp_path, old, new, message):
    p = _camera_yaml(shared_data, tmp_path, old, new)
    with pytest.raises(DatasetError, match=message.replace("[", r"\[")) as e:
        read_camera_yaml(p)
    assert e.value.path == str(p)


def test_single_row_imu_file(tmp_path):
    with pytest.raises(DatasetError, match="1 IMU sample") as e:
        read_euroc_imu(_imu(tmp_path / "imu.csv", [1000]))
    assert e.value.line == 2


def test_sim_out_naming_a_file(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    err = _cli_error(["sim", "pure-rotation", "--duration", "0.2", "--out", str(f)], capsys)
    assert f"{f} is a file" in err


# -- memory and time bounded by the input's size ----------------------------------------------------------

def _alias_bomb(levels=30) -> str:
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{k}: &a{k} [*a{k - 1}, *a{k - 1}, *a{k - 1}, *a{k - 1}, *a{k - 1}, *a{k - 1}, *a{k - 1}, *a{k - 1}, "
              f"*a{k - 1}]" for k in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("field", ["intrinsics", "gyroscope_noise_density"])
def test_yaml_alias_bomb_is_cheap(shared_data, tmp_path, field):
    """9^30 elements by reference: the error message prints a bounded prefix (was 70-97 s, 2.3 GB)."""
    name = "cam0" if field == "intrinsics" else "imu0"
    src = (shared_data / f"euroc/V1_01_easy/mav0/{name}/sensor.yaml").read_text()
    lines = [ln if not ln.startswith(field + ":") else f"{field}: *a29" for ln in src.splitlines()]
    p = tmp_path / "bomb.yaml"
    p.write_text(_alias_bomb() + "\n".join(lines[1:]) + "\n")
    start = time.perf_counter()
    with pytest.raises(DatasetError) as e:
        (read_camera_yaml if name == "cam0" else read_imu_yaml)(p)
    assert time.perf_counter() - start < 5.0  # a generous bound on a loaded machine; measured ~10 ms
    assert e.value.field == field and len(str(e.value)) < 400


def _peak_mb(fn) -> float:
    tracemalloc.start()
    try:
        fn()
    except DatasetError:
        pass
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


@pytest.mark.slow
def test_index_fields_do_not_allocate_by_value(shared_data, tmp_path):
    lines = (shared_data / TRACKS).read_text().splitlines()
    k = max(i for i, ln in enumerate(lines) if ln.startswith("vision_feature,"))
    row = lines[k].split(",")
    row[4] = "200000000"  # frame_idx 2e8 on the last feature row
    eq = tmp_path / "eq.csv"
    eq.write_text("\n".join(lines[:k] + [",".join(row)] + lines[k + 1:]) + "\n")
    with pytest.raises(DatasetError, match="have no feature rows") as e:
        load_track_file(eq)
    assert e.value.field == "frame_idx"
    assert _peak_mb(lambda: load_track_file(eq)) < 200  # 2e8 frames would be 1.6 GB
    tr = tmp_path / "tracks.csv"
    tr.write_text("#t,frame,track_id,u,v,x_n,y_n,b_x,b_y,b_z,outlier\n"
                  "1000,0,1,1,1,0,0,0,0,1,0\n2000,300000000,1,1,1,0,0,0,0,1,0\n")
    with pytest.raises(DatasetError, match="have no rows") as e:
        read_tracks(tr)
    assert _peak_mb(lambda: read_tracks(tr)) < 50  # 3e8 frames would be 2.4 GB


def test_eqvio_zero_quaternion_and_zero_focal_length(shared_data, tmp_path):
    """A zero T_ci quaternion made NaN extrinsics (7.8 m ATE instead of 1 cm); camera_fx 0 a ZeroDivisionError."""
    src = (shared_data / TRACKS).read_text().splitlines()
    for key, field in (("T_ci_qw", "T_ci_qw..T_ci_qz"), ("camera_fx", "camera_fx..camera_cy")):
        lines = [ln if not ln.endswith("," + key + "," + ln.split(",")[-1]) or not ln.startswith("meta")
                 else ln.rsplit(",", 1)[0] + ",0" for ln in src]
        assert lines != src
        if key == "T_ci_qw":  # all four components zero
            lines = [ln.rsplit(",", 1)[0] + ",0" if ln.startswith("meta") and ",T_ci_q" in ln else ln for ln in lines]
        p = tmp_path / "eq.csv"
        p.write_text("\n".join(lines) + "\n")
        with pytest.raises(DatasetError, match="norm 0, not 1" if key == "T_ci_qw" else "fx, fy > 0") as e:
            load_track_file(p)
        assert e.value.field == field and e.value.path == str(p)
