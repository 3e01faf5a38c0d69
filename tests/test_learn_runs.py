"""The training run's bookkeeping (numpy only): which validation point is kept as the best."""

from __future__ import annotations

import io

import pytest
from linefollow.learn.runs import Run


def _points(run: Run, points: list[tuple[int, float]]) -> list[bool]:
    return [
        run.point({"lost": lost, "mean_abs_error_mm": err, "env_steps": i}, line="")
        for i, (lost, err) in enumerate(points)
    ]


POINTS = [(5, 9.0), (2, 6.8), (2, 6.9), (3, 6.0), (1, 7.5), (1, 7.4)]


def test_the_best_point_has_the_fewest_lost_then_the_lowest_mean_error(tmp_path):
    run = Run(tmp_path, log=io.StringIO())
    assert _points(run, POINTS) == [True, True, False, False, True, True]
    assert run.best == (1, 7.4)


def test_with_later_wins_ties_a_point_as_few_lost_as_the_best_replaces_it(tmp_path):
    run = Run(tmp_path, log=io.StringIO(), later_wins_ties=True)
    # the third point ties on lost with a higher mean |e|: kept; the fourth loses more: not
    assert _points(run, POINTS) == [True, True, True, False, True, True]
    assert run.best == (1, 7.4)


def test_a_race_point_ranks_by_its_progress_rate_less_its_error_share(tmp_path):
    run = Run(tmp_path, log=io.StringIO())
    # scores 1.9·0.94 = 1.786, 1.95·0.93 = 1.8135, 1.92·0.95 = 1.824, then a loss, then a crawl
    race = [(0, 1.90, 3.0), (0, 1.95, 3.5), (0, 1.92, 2.5), (1, 1.99, 2.0), (0, 1.00, 0.5)]
    kept = [
        run.point(
            {"lost": lost, "progress_rate_m_s": rate, "mean_abs_error_mm": err, "env_steps": i},
            line="",
        )
        for i, (lost, rate, err) in enumerate(race)
    ]
    assert kept == [True, True, True, False, False]
    assert run.best == pytest.approx((0, -1.92 * 0.95))
