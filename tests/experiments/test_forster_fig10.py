import numpy as np

from previo.cli import main
from previo.experiments import forster_fig10


def test_first_order_update_error_is_small_and_quadratic():
    errors = forster_fig10.simulate(runs=100, samples=100, seed=1)
    med = {m: np.median(e, axis=0) for m, e in errors.items()}
    # second order in |db|: (0.2 / 0.04)^2 = 25; allow the spread of 100 random motions
    ratio = med[0.2] / med[0.04]
    assert np.all((ratio > 12) & (ratio < 50)), ratio
    # and small next to the correction itself: a 0.2 rad/s gyro-bias change tilts gravity by 0.05 rad
    # over 0.5 s, a velocity change of ~0.25 m/s; the first-order update leaves ~3% of it
    assert med[0.2][0] < 1e-4 and med[0.2][1] < 0.012 and med[0.2][2] < 0.002


def test_cli_writes_table_and_plot(tmp_path, capsys):
    assert main(["reproduce", "forster-fig10", "--runs", "20", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "forster_fig10.png").stat().st_size > 10_000
    assert "position [m]" in capsys.readouterr().out
