"""The progress bar of eda-ros campaign and sweep: counts, and an ETA only once it means something."""

import io

import pytest

import eda_ros.progress as progress


def test_eta_after_the_first_round_of_workers_then_from_the_interval_between_results(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    now = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    out = io.StringIO()
    bar = progress.ProgressBar(total=10, workers=2, stream=out)
    lines = []
    # a resumed run: 4 trials were done before; results at t = 105, 105.1 (first round), 107, 109
    for t, done in ((105.0, 5), (105.1, 6), (107.0, 7), (109.0, 8)):
        now[0] = t
        bar.update(done, ok=done - 1)
        lines.append(out.getvalue().split("\r")[-1])
    bar.close()
    assert all("ETA --" in line for line in lines[:2])
    assert "nan" not in out.getvalue()
    assert "7/10 trials, 6 succeeded, 7 s, ETA 3 s" in lines[2]  # (107 - 105) / 2 intervals * 3 left
    assert "8/10 trials, 7 succeeded, 9 s, ETA 3 s" in lines[3]  # 4 s / 3 intervals * 2 left = 2.7
    assert lines[3].startswith("[" + "#" * 24 + " " * 6 + "]")
    assert out.getvalue().endswith("\n")
