"""Bad input: every malformed-input case gives a DatasetError naming file, line and field, or a documented
repair with a DatasetWarning (an exact duplicate IMU row is dropped)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from previo.datasets import (
    DatasetError,
    DatasetWarning,
    load_euroc,
    load_rosbag,
    load_track_file,
    read_camera_yaml,
    read_euroc_groundtruth,
    read_euroc_imu,
    read_imu_yaml,
    read_tracks,
    read_tum,
    write_euroc,
    write_rosbag,
    write_tracks,
)
from previo.sim import scenario, simulate

HEADER = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n"


def _imu_rows(n=6, t0=1000, dt=5_000_000):
    return [f"{t0 + k * dt},0.01,-0.02,0.03,0.1,0.2,9.8" for k in range(n)]


def _write(path, lines, header=HEADER):
    path.write_text(header + "\n".join(lines) + "\n")
    return path


def _expect(exc, path, line, field):
    msg = str(exc.value)
    assert str(path) in msg, msg
    assert exc.value.path == str(path)
    assert exc.value.line == line, msg
    assert exc.value.field == field, msg
    if line is not None:
        assert f":{line}:" in msg
    if field is not None:
        assert f"'{field}'" in msg


# -- IMU csv -----------------------------------------------------------------------------------------------

def test_imu_non_monotonic_timestamp(tmp_path):
    rows = _imu_rows()
    rows[3], rows[4] = rows[4], rows[3]
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="non-monotonic") as e:
        read_euroc_imu(p)
    _expect(e, p, 6, "timestamp")  # header is line 1, row k on line k + 2: row 4 goes back in time


def test_imu_duplicate_timestamp_with_other_values(tmp_path):
    rows = _imu_rows()
    rows.insert(3, rows[2].replace("0.01,", "0.02,", 1))
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="duplicate timestamp .* different values") as e:
        read_euroc_imu(p)
    _expect(e, p, 5, "timestamp")


def test_imu_exact_duplicate_row_is_dropped_with_a_warning(tmp_path):
    rows = _imu_rows()
    rows.insert(3, rows[2])
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.warns(DatasetWarning, match=r"dropped 1 exact duplicate IMU row\(s\), first at line 5"):
        imu = read_euroc_imu(p)
    assert len(imu) == 6 and np.all(np.diff(imu.t_ns) > 0)


@pytest.mark.parametrize("bad,field", [("nan", "w_y"), ("inf", "w_y"), ("", "w_y"), ("abc", "w_y")])
def test_imu_nan_inf_empty_or_text_value(tmp_path, bad, field):
    rows = _imu_rows()
    rows[2] = rows[2].replace("-0.02", bad)
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError) as e:
        read_euroc_imu(p)
    _expect(e, p, 4, field)


def test_imu_truncated_line(tmp_path):
    rows = _imu_rows()
    rows[4] = rows[4].rsplit(",", 2)[0]
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="truncated line") as e:
        read_euroc_imu(p)
    _expect(e, p, 6, "a_y")  # the first missing field


def test_imu_bad_timestamp(tmp_path):
    rows = _imu_rows()
    rows[1] = "12.5" + rows[1][rows[1].index(","):]
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="integer") as e:
        read_euroc_imu(p)
    _expect(e, p, 3, "timestamp")


def test_gyro_in_degrees_per_second(tmp_path):
    rows = _imu_rows()
    rows[2] = rows[2].replace("0.03,", "85.9,", 1)  # 1.5 rad/s written in deg/s
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="deg/s") as e:
        read_euroc_imu(p)
    _expect(e, p, 4, "w_z")


def test_accelerometer_in_g(tmp_path):
    rows = [r.replace(",0.1,0.2,9.8", ",0.01,0.02,1.0") for r in _imu_rows()]
    p = _write(tmp_path / "imu.csv", rows)
    with pytest.raises(DatasetError, match="in g") as e:
        read_euroc_imu(p)
    _expect(e, p, None, "a_x")


def test_missing_files(tmp_path):
    p = tmp_path / "nope.csv"
    with pytest.raises(DatasetError, match="file not found") as e:
        read_euroc_imu(p)
    _expect(e, p, None, None)
    with pytest.raises(DatasetError, match="dataset folder not found"):
        load_euroc(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="not a EuRoC ASL folder"):
        load_euroc(tmp_path / "empty")
    (tmp_path / "noimu" / "mav0").mkdir(parents=True)
    with pytest.raises(DatasetError, match="imu0/data.csv: file not found"):
        load_euroc(tmp_path / "noimu")


# -- EuRoC folder: images, camera list, sensor.yaml ---------------------------------------------------------

@pytest.fixture()
def small_euroc(shared_data, tmp_path):
    src = shared_data / "euroc" / "V1_01_easy" / "mav0"
    dst = tmp_path / "seq" / "mav0"
    (dst / "imu0").mkdir(parents=True)
    (dst / "imu0" / "data.csv").write_text("".join((src / "imu0" / "data.csv").read_text().splitlines(True)[:400]))
    shutil.copy(src / "imu0" / "sensor.yaml", dst / "imu0")
    shutil.copytree(src / "cam0", dst / "cam0")
    for f in (dst / "cam0").rglob("*"):
        f.chmod(0o644 if f.is_file() else 0o755)
    (dst / "cam0").chmod(0o755)
    return dst


def test_missing_image_is_an_error_naming_the_line(small_euroc):
    first = sorted((small_euroc / "cam0" / "data").iterdir())[3]
    first.unlink()
    with pytest.raises(DatasetError, match="not found") as e:
        load_euroc(small_euroc.parent)
    _expect(e, small_euroc / "cam0" / "data.csv", 5, "filename")
    assert first.name in str(e.value)


def test_missing_image_can_be_dropped_with_a_warning(small_euroc):
    sorted((small_euroc / "cam0" / "data").iterdir())[3].unlink()
    with pytest.warns(DatasetWarning, match="dropped 1 frame"):
        d = load_euroc(small_euroc.parent, missing_images="drop")
    assert len(d.frames) == 19


def test_unreadable_image(small_euroc):
    img = min((small_euroc / "cam0" / "data").iterdir())
    img.write_bytes(b"not a png")
    d = load_euroc(small_euroc.parent)
    with pytest.raises(DatasetError, match="could not be decoded") as e:
        d.frames.image(0)
    assert str(img) in str(e.value)


def test_camera_list_duplicate_and_truncated(small_euroc):
    csv = small_euroc / "cam0" / "data.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:3] + [lines[2]] + lines[3:]) + "\n")
    with pytest.raises(DatasetError, match="duplicate timestamp") as e:
        load_euroc(small_euroc.parent)
    _expect(e, csv, 4, "timestamp")
    csv.write_text("\n".join(lines[:3] + [lines[3].split(",")[0]] + lines[4:]) + "\n")
    with pytest.raises(DatasetError, match="truncated") as e:
        load_euroc(small_euroc.parent)
    _expect(e, csv, 4, "filename")


def test_sensor_yaml_errors(small_euroc):
    cam = small_euroc / "cam0" / "sensor.yaml"
    text = cam.read_text()
    cam.write_text(text.replace("intrinsics: [458.654, 457.296, 367.215, 248.375]", "intrinsics: [458.654, 457.296]"))
    with pytest.raises(DatasetError, match="expected a list of 4 numbers") as e:
        read_camera_yaml(cam)
    _expect(e, cam, None, "intrinsics")
    cam.write_text(text.replace("0.0148655429818, -0.999880929698", "1.5, -0.999880929698"))
    with pytest.raises(DatasetError, match="not a rigid transform") as e:
        read_camera_yaml(cam)
    _expect(e, cam, None, "T_BS")
    cam.write_text(text.replace("distortion_model: radial-tangential", "distortion_model: fov"))
    with pytest.raises(DatasetError, match="not supported"):
        read_camera_yaml(cam)
    cam.write_text(text + "\nbad: [unclosed\n")
    with pytest.raises(DatasetError, match="invalid YAML"):
        read_camera_yaml(cam)
    imu = small_euroc / "imu0" / "sensor.yaml"
    imu.write_text(imu.read_text().replace("gyroscope_noise_density", "gyro_density"))
    with pytest.raises(DatasetError, match="missing") as e:
        read_imu_yaml(imu)
    _expect(e, imu, None, "gyroscope_noise_density")


# -- ground truth, TUM, track files, EqVIO, bags -------------------------------------------------------------

def test_groundtruth_errors(tmp_path):
    row = "{t},1,2,3,1,0,0,0,0,0,0,0,0,0,0,0,0"
    p = _write(tmp_path / "gt.csv", [row.format(t=t) for t in (10, 20, 15)], header="#t,...\n")
    with pytest.raises(DatasetError, match="non-monotonic") as e:
        read_euroc_groundtruth(p)
    _expect(e, p, 4, "timestamp")
    p = _write(tmp_path / "gt.csv", [row.format(t=10), row.format(t=20).replace(",1,0,0,0,", ",0.5,0,0,0,")],
               header="#t,...\n")
    with pytest.raises(DatasetError, match="quaternion norm") as e:
        read_euroc_groundtruth(p)
    _expect(e, p, 3, "q_w")


def test_tum_errors(tmp_path):
    p = tmp_path / "t.txt"
    p.write_text("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0\n")
    with pytest.raises(DatasetError, match="truncated") as e:
        read_tum(p)
    _expect(e, p, 3, "qz")
    p.write_text("1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n")
    with pytest.raises(DatasetError, match="non-monotonic") as e:
        read_tum(p)
    _expect(e, p, 2, "timestamp")
    p.write_text("1.0 0 nan 0 0 0 0 1\n")
    with pytest.raises(DatasetError, match="not finite") as e:
        read_tum(p)
    _expect(e, p, 1, "y")


def test_track_file_errors(tmp_path):
    d = simulate(scenario("pure-rotation", duration=0.2))
    p = tmp_path / "tracks.csv"
    write_tracks(p, d.tracks)
    lines = p.read_text().splitlines()
    fields = lines[5].split(",")
    p.write_text("\n".join(lines[:5] + [",".join(fields[:1] + ["1"] + fields[2:])] + lines[6:]) + "\n")
    with pytest.raises(DatasetError) as e:  # frame index changed: its stamp no longer matches
        read_tracks(p, d.tracks.frame_t_ns)
    _expect(e, p, 6, "timestamp")
    p.write_text("\n".join(lines[:5] + [",".join(fields[:7] + ["0.5", "0.5", "0.5"] + fields[10:])] + lines[6:]) + "\n")
    with pytest.raises(DatasetError, match="bearing norm") as e:
        read_tracks(p)
    _expect(e, p, 6, "b_x")
    p.write_text("\n".join(lines[:6] + [lines[5]] + lines[6:]) + "\n")
    with pytest.raises(DatasetError, match="observed twice") as e:
        read_tracks(p)
    assert e.value.field == "track_id"


def test_eqvio_errors(shared_data, tmp_path):
    src = (shared_data / "eqvio" / "V1_01_easy_first30s_tracks.csv").read_text().splitlines()
    p = tmp_path / "eq.csv"
    k = next(i for i, ln in enumerate(src) if ln.startswith("imu,")) + 2
    p.write_text("\n".join(src[:k] + [src[k].rsplit(",", 3)[0]] + src[k + 1:]) + "\n")
    with pytest.raises(DatasetError, match="truncated") as e:
        load_track_file(p)
    assert e.value.line == k + 1 and e.value.path == str(p)
    bad = src[k].split(",")
    bad[8] = "x"  # gz
    p.write_text("\n".join(src[:k] + [",".join(bad)] + src[k + 1:]) + "\n")
    with pytest.raises(DatasetError, match="not a number") as e:
        load_track_file(p)
    _expect(e, p, k + 1, "gz")
    p.write_text("\n".join(ln for ln in src if not ln.startswith("meta,,,,,,,,,,,,,,,,,,,,camera_fx")) + "\n")
    with pytest.raises(DatasetError, match="missing meta rows") as e:
        load_track_file(p)
    assert "camera_fx" in e.value.field


def test_bag_errors(tmp_path):
    d = simulate(scenario("pure-rotation", duration=0.2))
    bag = tmp_path / "s.bag"
    write_rosbag(d, bag)
    with pytest.raises(DatasetError, match="no topic /imu1") as e:
        load_rosbag(bag, imu_topic="/imu1")
    assert e.value.field == "topic" and str(bag) in str(e.value)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"junk")
    with pytest.raises(DatasetError, match="cannot open as a ROS bag"):
        load_rosbag(junk)
    with pytest.raises(DatasetError, match="bag not found"):
        load_rosbag(tmp_path / "missing.bag")


def test_simulated_folder_without_images_reports_it(tmp_path):
    d = simulate(scenario("pure-rotation", duration=0.2))
    write_euroc(d, tmp_path)
    e = load_euroc(tmp_path)
    with pytest.raises(DatasetError, match="no images"):
        e.frames.image(0)


def test_imu_gap_is_reported_not_repaired(tmp_path):
    rows = _imu_rows(20)
    del rows[8:12]  # 4 samples lost: a 25 ms interval in a 5 ms stream
    p = _write(tmp_path / "imu.csv", rows)
    imu = read_euroc_imu(p)
    assert len(imu) == 16
    assert imu.gaps() == [(1000 + 7 * 5_000_000, 0.025)]
    from previo.datasets import Dataset

    assert "1 gap(s), longest 25.0 ms" in Dataset("x", imu).summary()
