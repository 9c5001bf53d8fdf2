"""scripts/update_numbers.py rewrites the generated regions of README.md, docs/*.md and docs/measurements/*.md from the
commands' output: every region names a measurement whose parser gives all the template's fields (checked on saved
outputs of the commands in tests/cli/data), and rewriting fills, stamps and keeps the template."""

import importlib.util
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = pathlib.Path(__file__).parent / "data"
spec = importlib.util.spec_from_file_location("update_numbers", REPO / "scripts" / "update_numbers.py")
un = importlib.util.module_from_spec(spec)
spec.loader.exec_module(un)

SAVED = {"liu-table1": "liu_table1_output.txt", "demo": "demo_output.txt", "martinelli-ekf": "martinelli_ekf_output.txt",
         "incremental-growth": "incremental_growth_output.txt", "incremental-isam2": "incremental_isam2_output.txt",
         "incremental-reobserved": "incremental_reobserved_output.txt"}


def values(name):
    return un.MEASUREMENTS[name][1]((DATA / SAVED[name]).read_text())


def test_every_region_is_filled_by_its_measurement():
    found = un.regions()
    names = {n for _, n, _ in found}
    assert set(SAVED) == names == set(un.MEASUREMENTS)  # every measurement has a region and a saved output
    for path, name, template in found:
        missing = un.template_fields(template) - set(values(name)) - {"commit", "date", "load"}
        assert not missing, f"{path.name}: region {name} needs {missing}"
        template.format_map({"commit": "abc1234", "date": "2026-12-17", "load": 0.5, **values(name)})  # as written
    assert {p.name for p, n, _ in found if n == "liu-table1"} == {"README.md", "liu.md"}


def test_parsers_read_the_numbers():
    liu = values("liu-table1")
    assert (liu["naive_150_s"], liu["euler_150_s"], liu["manifold_150_s"]) == (8.3509, 2.4681, 3.9228)
    assert liu["naive_10_states"] == 91 and liu["manifold_10_iters"] == 19
    assert liu["naive_over_manifold_10"] == pytest.approx(0.2199 / 0.0451)
    demo = values("demo")
    assert (demo["frames"], demo["ate_cm"], demo["total_s"], demo["images_mb"]) == (121, 0.06, 23.2, 44.0)
    ekf = values("martinelli-ekf")
    assert ekf["trials"] == 20 and ekf["div_s120_a0"] == 0.70 and ekf["pos_s130_a6"] == 0.880
    assert (ekf["cf_scale_min"], ekf["cf_pos_max"]) == (0.001, 98.02)


def test_incremental_parsers_read_the_bench_tables():
    growth = values("incremental-growth")
    assert {f"med_{n}" for n in (600, 3000, 12000)} <= set(growth)
    assert all(growth[f"kb_per_kf_{n}"] > 0 for n in (600, 3000, 12000))
    for name in ("incremental-isam2", "incremental-reobserved"):
        v = values(name)
        text = (DATA / SAVED[name]).read_text()
        # the ratio columns are the bench's own ratios of the medians and p95s it printed (two decimals)
        assert v["ratio_landmark_med"] == pytest.approx(v["isam2_projection_med"] / v["previo_landmark_med"], rel=0.02)
        assert f"{v['previo_landmark_ate']:.3f}" in text and f"{v['isam2_projection_ate']:.3f}" in text
    assert "ratio_structureless_p95" in values("incremental-isam2")
    assert "previo_structureless_med" not in values("incremental-reobserved")  # run with --no-smart
    reobserved = values("incremental-reobserved")  # run with --converged: both graphs' MAP
    assert 0 < reobserved["isam2_projection_map"] < 1 and 0 < reobserved["previo_landmark_map"] < 1
    assert 0 < reobserved["isam2_projection_to_map"] < 1 and 0 < reobserved["previo_landmark_to_map"] < 1


def test_rewrite_fills_stamps_and_keeps_the_template():
    text = ("intro\n  <!-- numbers:demo\n  ATE {ate_cm:.2f} cm in {total_s:.0f} s\n  -->\n  old text\n"
            "  <!-- /numbers:demo measured at commit 0000000, 2020-01-01, load 9.0 -->\nafter\n"
            "<!-- numbers:liu-table1\n{naive_10_s}\n-->\nuntouched\n<!-- /numbers:liu-table1 -->\n")
    new, n = un.rewrite(text, "demo", {"ate_cm": 0.4912, "total_s": 31.4}, " measured at commit abc1234, 2026-12-17, load 0.3 ")
    assert n == 1
    assert ("  -->\n  ATE 0.49 cm in 31 s\n  <!-- /numbers:demo measured at commit abc1234, 2026-12-17, load 0.3 -->\n"
            "after\n") in new
    assert "  <!-- numbers:demo\n  ATE {ate_cm:.2f} cm in {total_s:.0f} s\n  -->" in new and "old text" not in new
    assert "untouched" in new  # another measurement's region is left alone
    again, _ = un.rewrite(new, "demo", {"ate_cm": 0.4912, "total_s": 31.4}, " measured at commit abc1234, 2026-12-17, load 0.3 ")
    assert again == new


def test_check_and_unknown_names(capsys):
    assert un.main(["--check"]) == 0
    with pytest.raises(SystemExit):
        un.main(["no-such-measurement"])
    assert "give measurement names among liu-table1, demo, martinelli-ekf" in capsys.readouterr().err
