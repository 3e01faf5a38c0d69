"""The training run's bookkeeping (numpy only): which validation point is kept as the best."""

from __future__ import annotations

import io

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


def test_a_race_point_ranks_the_faster_first_then_the_lower_error(tmp_path):
    run = Run(tmp_path, log=io.StringIO())
    race = [(0, 1.90, 3.0), (0, 1.95, 3.5), (0, 1.951, 3.2), (1, 1.99, 2.0), (0, 1.80, 1.0)]
    kept = [
        run.point(
            {"lost": lost, "progress_rate_m_s": rate, "mean_abs_error_mm": err, "env_steps": i},
            line="",
        )
        for i, (lost, rate, err) in enumerate(race)
    ]
    # 1.951 m/s ties 1.95 to 0.01 m/s and has less error; a loss or a slower point never wins
    assert kept == [True, True, True, False, False]
    assert run.best == (0, -1.95, 3.2)
