"""Progress bars: a disabled one is a stand-in (tqdm is imported only for a bar that is shown; that a run
does not import it is checked in tests/cli/test_startup.py)."""

from __future__ import annotations

from previo.datasets.csvio import progress_bar


def test_a_disabled_bar_iterates_and_ignores_updates():
    bar = progress_bar(range(3), disable=True, desc="x")
    assert list(bar) == [0, 1, 2]
    bar.update(5)
    bar.close()
    assert list(progress_bar(disable=True, total=4)) == []

