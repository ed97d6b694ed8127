"""The front's shared text output (quadopt._console), used by the CLI and the demo."""

from __future__ import annotations

import quadopt as q
from quadopt._console import call_with_progress, format_changes, progress_bar


def test_progress_bar_counts_on_stderr_and_ends_the_line(capsys):
    assert progress_bar(False, "map") is None
    bar = progress_bar(True, "map")
    for done in range(1, 5):
        bar(done, 4)
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\r") == 4 and err.endswith("] 4/4\n")
    assert "map [" + "#" * 28 + "] 4/4" in err


def test_sweeps_get_the_progress_callback_only_if_they_take_one():
    seen = []

    def with_progress(x, progress=None):
        seen.append(progress)
        return 2 * x

    def without(x):
        return 3 * x

    def cb(done, total):
        return None

    assert call_with_progress(with_progress, 1, progress=cb) == 2 and seen == [cb]
    assert call_with_progress(without, 1, progress=cb) == 3


def test_changes_name_each_changed_coefficient():
    p = q.side_to_side(0.3, 8.0)
    assert format_changes(p, p) == "  (nothing changed)"
    text = format_changes(p, p.scaled(0.5).with_omega(4.0))
    # side-to-side is x = A cos(omega t): a1 = (A, 0, 0), halved; the period doubles
    assert text.splitlines() == ["  omega 8 -> 4 rad/s (period 0.7854 -> 1.571 s)",
                                 "  a1 [0.3, 0.0, 0.0] -> [0.15, 0.0, 0.0] m"]
