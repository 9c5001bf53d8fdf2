"""`previo sim ... --render` writes cam0 images at the camera stamps (previo.sim.render, as `previo demo`),
which `previo run` then reads through the front-end; a camera without an image size is refused."""

import json

import cv2
import pytest

from previo.cli import main


@pytest.mark.slow
def test_sim_render_writes_images_that_previo_run_uses(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["sim", "standstill-start", "--duration", "5", "--render", "--out", str(out), "--quiet"]) == 0
    cam = out / "mav0" / "cam0"
    rows = [ln.split(",") for ln in (cam / "data.csv").read_text().splitlines()[1:]]
    assert len(rows) == 101  # 5 s at 20 Hz, both ends
    img = cv2.imread(str(cam / "data" / rows[50][1].strip()), cv2.IMREAD_UNCHANGED)
    assert img.shape == (480, 752) and img.std() > 10  # a textured room, not a blank frame
    assert (out / "mav0" / "tracks0" / "data.csv").exists()  # the simulator's tracks stay beside the images
    assert main(["run", str(out), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["input"] == "images" and info["frames"]["posed"] > 50


def test_sim_render_refuses_a_bearings_only_camera(tmp_path, capsys):
    assert main(["sim", "martinelli-vi", "--render", "--out", str(tmp_path / "m"), "--quiet"]) == 1
    assert "bearings-only camera" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
