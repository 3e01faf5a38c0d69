"""Replaying benchmark episodes: a row of results.json runs again bit for bit, from Python and
from the command line, with its video and its Rerun recording; the lost episodes' videos and the
report's links to them; the refusals, each naming what is wrong."""

import json

import imageio.v2 as imageio
import numpy as np
import pytest
from linefollow.benchmark import DEFAULT_SUITE, run_benchmark, write_outputs
from linefollow.benchmark import __main__ as bench_cli
from linefollow.benchmark import replay as rp
from linefollow.evaluation import episodes
from linefollow.evaluation.contenders import resolve
from linefollow.evaluation.metrics import trace_digest

#: Small frames and short episodes: the replay's claims do not depend on the size.
SMALL_SUITE = dict(width=80, height=60)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A small run under distractors: k·Z, the full system and random actions (which act on the
    whole batch at once), two tracks × two seeds."""
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.4", "random:seed=2"],
        seeds=[0, 1],
        conditions=["distractors"],
        duration_s=6.0,
        **SMALL_SUITE,
    )
    res = run_benchmark(["kz", "paper", "random"], suite, progress=False)
    out = tmp_path_factory.mktemp("bench")
    paths = write_outputs(res, out, pictures=False)
    return res, paths["json"]


def _key(row):
    return (row["policy"], row["track"], row["condition"], row["seed"])


def test_every_row_carries_its_place_in_the_batch_and_its_trace_digest(run):
    res, _ = run
    for policy in ("kz", "paper", "random"):
        rows = res.select(policy=policy)
        assert [r["env_index"] for r in rows] == list(range(4))
        assert {r["num_envs"] for r in rows} == {4}
    for row in res.rows:
        assert row["trace_sha256"] == trace_digest(res.traces[_key(row)])
    digests = {r["trace_sha256"] for r in res.rows}
    assert len(digests) == len(res.rows), "different episodes, different digests"


@pytest.mark.parametrize("policy", ["kz", "paper", "random"])
def test_a_replayed_row_is_the_runs_episode_bit_for_bit(run, policy):
    res, results_json = run
    rows = rp.load_rows(results_json)
    # the last env of the batch: random's actions there come from the end of each draw
    k = max(i for i, r in enumerate(rows) if r["policy"] == policy)
    assert rows[k]["env_index"] == 3
    r = rp.replay(rows, k)
    ran = res.traces[_key(rows[k])]
    assert r.same_figures and r.same_trace, (r.metrics, rows[k])
    for name in ("t", "x", "y", "lateral_error", "progress", "omega", "v"):
        assert np.array_equal(getattr(r.trace, name), getattr(ran, name)), name
    assert r.trace.final == ran.final


def test_random_actions_replayed_in_a_batch_of_their_own_are_another_episode(run):
    """Why a row says where it sat in its batch: random draws one array for the whole batch, so
    the same env and seed alone in a batch gets other actions."""
    res, results_json = run
    rows = rp.load_rows(results_json)
    k = max(i for i, r in enumerate(rows) if r["policy"] == "random")
    c = resolve("random")
    alone, _ = episodes.run_episodes(
        c.binder,
        {"config": json.loads(rows[k]["env_config"])},
        [rows[k]["seed"]],
        rows[k]["max_steps"],
        rows[k]["max_omega"],
    )
    assert trace_digest(alone[0]) != rows[k]["trace_sha256"]


def test_rows_without_their_place_in_the_batch_take_it_from_the_rows_order(run):
    res, results_json = run
    rows = rp.load_rows(results_json)
    old = [{k: v for k, v in r.items() if k not in ("env_index", "num_envs")} for r in rows]
    k = max(i for i, r in enumerate(rows) if r["policy"] == "random") - 1
    assert rp.replay(old, k).same_trace


def test_the_replay_command_writes_the_episodes_video_and_rerun_recording(run, tmp_path, capsys):
    from rerun.chunk import RrdReader

    res, results_json = run
    rows = rp.load_rows(results_json)
    k = next(i for i, r in enumerate(rows) if r["policy"] == "paper")
    video, rrd = tmp_path / "ep.mp4", tmp_path / "ep.rrd"
    code = bench_cli.main(
        [
            "replay",
            str(results_json),
            "--episode",
            str(k),
            "--video",
            str(video),
            "--rerun",
            str(rrd),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "figures: the run's" in out and f"{rows[k]['trace_sha256']}: the run's" in out
    steps = rows[k]["steps"]
    reader = imageio.get_reader(video)
    meta = reader.get_meta_data()
    frames = [f for f in reader]
    assert len(frames) == steps + 1  # the reset's picture and one per step
    assert meta["fps"] == pytest.approx(1.0 / rows[k]["dt"])
    chunks = [c for c in RrdReader(str(rrd)).store().stream() if c.entity_path == "/env0/camera"]
    assert sum(c.num_rows for c in chunks) == steps + 1


def test_record_lost_writes_each_lost_episodes_last_seconds_and_the_report_links_them(tmp_path):
    out, lost_dir = tmp_path / "bench", tmp_path / "lost"
    code = bench_cli.main(
        [
            "--policy",
            "random",
            "--tracks",
            "circle:radius=0.4",
            "--seeds",
            "3",
            "--conditions",
            "clean",
            "--duration",
            "20",
            "--no-plots",
            "--quiet",
            "--out",
            str(out),
            "--record-lost",
            str(lost_dir),
        ]
    )
    assert code == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    lost = [r for r in rows if r["lost_at_s"] is not None]
    assert lost, "random actions lose the 0.4 m circle"
    report = (out / "results.md").read_text()
    assert "**Lost episodes**" in report
    for r in lost:
        video = lost_dir / rp.lost_video_name(r)
        frames = [f for f in imageio.get_reader(video)]  # (list() asks its length: inf)
        # the last 10 s up to the loss (250 steps and the picture before them), or all of it
        assert len(frames) == min(r["steps"], 250) + 1, (r["steps"], len(frames))
        assert f"](../lost/{video.name})" in report
    assert len([r for r in rows if r["lost_at_s"] is None]) + len(lost) == len(rows)


def test_an_episode_outside_the_results_is_refused_naming_the_range(run, capsys):
    _, results_json = run
    n = len(rp.load_rows(results_json))
    assert bench_cli.main(["replay", str(results_json), "--episode", str(n)]) == 2
    err = capsys.readouterr().err
    assert f"--episode {n} is outside the results: give 0 to {n - 1} ({n} episodes)" in err
    assert bench_cli.main(["replay", str(results_json), "--episode", "-1"]) == 2


def test_a_results_file_of_another_suite_version_is_refused_naming_both(run, tmp_path, capsys):
    _, results_json = run
    doc = json.loads(results_json.read_text())
    doc["suite"]["version"] = "2"
    other = tmp_path / "v2.json"
    other.write_text(json.dumps(doc))
    assert bench_cli.main(["replay", str(other), "--episode", "0"]) == 2
    err = capsys.readouterr().err
    assert "suite version '2'" in err and "replays suite version '3'" in err


def test_a_callable_policy_is_refused_with_what_to_do_instead(run):
    _, results_json = run
    rows = rp.load_rows(results_json)
    rows[0] = {**rows[0], "policy": "mine", "policy_config": json.dumps({"law": "callable"})}
    with pytest.raises(rp.ReplayError, match="Python callable"):
        rp.replay(rows, 0)


def test_a_gif_video_plays_at_the_control_rate(tmp_path):
    from PIL import Image

    frames = [np.full((60, 80, 3), 10 * i, np.uint8) for i in range(12)]
    path = rp.write_video(tmp_path / "ep.gif", frames, 25.0)
    with Image.open(path) as im:
        assert (im.n_frames, im.size, im.info["duration"]) == (12, (80, 60), 40)


def test_a_saved_policy_file_replays_from_its_file_and_is_refused_once_gone(tmp_path):
    from linefollow.learn.linear import LinearPixelPolicy

    weights = np.random.default_rng(0).normal(0.0, 0.5, 3 * 16)
    path = LinearPixelPolicy(weights=weights, bias=0.0, rows=3, cols=16).save(tmp_path / "lin.npz")
    suite = DEFAULT_SUITE.subset(
        tracks=["s-curve"], seeds=[0, 1, 2], conditions=["lighting"], duration_s=4.0, **SMALL_SUITE
    )
    res = run_benchmark([str(path)], suite, progress=False)
    rows = rp.load_rows(write_outputs(res, tmp_path / "bench", pictures=False)["json"])
    r = rp.replay(rows, 2)
    assert r.row["policy"] == "lin" and r.same_figures and r.same_trace
    path.unlink()
    with pytest.raises(rp.ReplayError, match=r"was loaded from .*lin\.npz, which is not here"):
        rp.replay(rows, 2)
