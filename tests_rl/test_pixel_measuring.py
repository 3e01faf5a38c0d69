"""The tools that measure the pixel agent (issue 33), each on a tiny run: the network's compute
bound beside the loop's rate, the validation's cost, ``--device``, the recipe knobs (a smaller
frame, a crop the saved model carries), the pixel time to skill, the pixel row of ``bench.py
--training`` and the recipe sweep (needs torch: scripts/test-rl.sh's pixel section runs this)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from linefollow.benchmark.loaders import resolve  # noqa: E402
from linefollow.evaluation import DEFAULT_SUITE, run_suite  # noqa: E402
from linefollow.learn import dagger, nets, skill  # noqa: E402

PERF = Path(__file__).resolve().parents[1] / "python-client" / "perf"

#: a tiny run's flags: 2 servers × 8 envs, 40×30 frames cropped to rows 5..25
TINY = [
    *("--timesteps", "2048", "--num-envs", "8", "--eval-every", "1024", "--eval-seeds", "1"),
    *("--eval-duration-s", "3", "--beta-steps", "1024", "--buffer", "2048", "--batch", "32"),
    *("--logger", "none"),
]
SMALL = ["--frame", "40,30", "--crop-rows", "5,25"]


def pixel_command(out, *flags):
    return [sys.executable, "-m", "linefollow.learn.pixel", "--out", str(out), *flags]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny run from the command line, on the CPU, its printed lines kept."""
    out = tmp_path_factory.mktemp("pixel-measuring")
    r = subprocess.run(
        pixel_command(out, "--max-wall-s", "120", "--device", "cpu", *TINY, *SMALL),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out, r.stdout, json.loads((out / "summary.json").read_text())


def test_the_trainer_prints_the_networks_compute_bound_beside_its_rate_and_the_share(run):
    _, printed, summary = run
    net = summary["network"]
    assert net["forward_us"] > 0 and net["update_us"] > 0
    assert net["bound_steps_per_s"] == pytest.approx(1e6 / (net["forward_us"] + net["update_us"]))
    share = summary["loop_steps_per_s"] / net["bound_steps_per_s"]
    assert summary["bound_share"] == pytest.approx(share, abs=1e-3)
    # the loop alone is faster than the run, whose wall time also holds its start and validations
    assert summary["loop_steps_per_s"] > summary["train_steps_per_s"]
    assert f"a compute bound of {net['bound_steps_per_s']:,.0f} env-steps/s" in printed
    assert f"the loop ran at {100 * summary['bound_share']:.0f}% of the network's bound" in printed


def test_the_validations_cost_is_printed_per_point_and_summed_in_the_summary(run):
    out, printed, summary = run
    curve = json.loads((out / "curve.json").read_text())
    v = summary["validation"]
    assert v["count"] == len(curve) == 2 and v["episodes"] == curve[0]["episodes"]
    each = [
        float(line.split("validation ")[1].split(" s")[0])
        for line in printed.splitlines()
        if "; validation " in line
    ]
    assert len(each) == 2 and v["seconds_each"] > 0
    assert v["total_s"] == pytest.approx(sum(each), abs=0.2)


def test_the_saved_model_carries_its_frame_and_crop_and_loads_without_flags(run):
    out, _, summary = run
    assert summary["recipe"]["env"]["width"] == 40 and summary["recipe"]["crop_rows"] == [5, 25]
    c = resolve(str(out / "best.pt"))
    net = c.binder(None).actor
    assert isinstance(net, nets.PixelNet) and net.rows == slice(5, 25)
    suite = DEFAULT_SUITE.subset(
        tracks=["circle:radius=0.6"], seeds=[0], conditions=["clean"], duration_s=2.0
    )
    rows = run_suite([c], suite, progress=False, keep_traces=False).rows  # 320×240 → 40×30
    assert len(rows) == 1 and np.isfinite(rows[0]["mean_abs_error_m"])


def test_a_cropped_network_reads_only_its_rows_and_the_whole_frame_crop_is_the_default():
    torch.manual_seed(0)
    cropped = nets.PixelNet(2, (8, 8), 16, 60, 80, crop_rows=(10, 40))
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (3, 60, 80, 3)).astype(np.uint8)
    other = frames.copy()
    other[:, :10] = 0
    other[:, 40:] = 255
    assert torch.equal(cropped(torch.from_numpy(frames))[0], cropped(torch.from_numpy(other))[0])
    # no crop and the crop of every row are the same network, bit for bit
    whole = nets.PixelNet(2, (8, 8), 16, 60, 80)
    every = nets.PixelNet(2, (8, 8), 16, 60, 80, crop_rows=(0, 60))
    every.load_state_dict(whole.state_dict())
    x = torch.from_numpy(frames)
    assert torch.equal(whole(x)[0], every(x)[0])


def test_the_default_recipe_keeps_the_whole_80x60_frame_on_the_cpu():
    d = dagger.DAggerRecipe().as_dict()
    assert (d["env"]["width"], d["env"]["height"], d["crop_rows"], d["device"]) == (
        80,
        60,
        [],
        "cpu",
    )
    assert "frame" not in d  # the frame lives in env alone


@pytest.mark.parametrize(
    "bad, field",
    [
        (dict(frame=(50, 30)), "DAggerRecipe.frame"),
        (dict(frame=(40,)), "DAggerRecipe.frame"),
        (dict(crop_rows=(20, 24)), "DAggerRecipe.crop_rows"),
        (dict(crop_rows=(0, 61)), "DAggerRecipe.crop_rows"),
        (dict(frame=(40, 30), crop_rows=(0, 40)), "DAggerRecipe.crop_rows"),
        (dict(updates_per_step=0), "DAggerRecipe.updates_per_step"),
        (dict(batch=300, buffer=200), "DAggerRecipe.batch"),
        (dict(device="tpu"), "DAggerRecipe.device"),
        (dict(hidden=0), "DAggerRecipe.hidden"),
        (dict(beta_steps=0), "DAggerRecipe.beta_steps"),
    ],
)
def test_bad_knobs_name_the_field_and_the_range(bad, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        dagger.DAggerRecipe(**bad)


def test_the_command_refuses_a_bad_frame_and_cuda_without_a_device_naming_the_flag(tmp_path):
    r = subprocess.run(
        pixel_command(tmp_path / "a", "--frame", "50,30"), capture_output=True, text=True
    )
    assert r.returncode == 2 and "DAggerRecipe.frame" in r.stderr
    r = subprocess.run(
        pixel_command(tmp_path / "b", "--device", "cuda", "--timesteps", "16", "--logger", "none"),
        capture_output=True,
        text=True,
    )
    if torch.cuda.is_available():
        assert r.returncode == 0, r.stderr
    else:
        assert r.returncode == 2 and "--device cuda: torch sees no CUDA device" in r.stderr


def test_the_compute_bound_leaves_the_network_as_it_was():
    recipe = dagger.DAggerRecipe(num_envs=4, batch=16, frame=(40, 30))
    torch.manual_seed(0)
    net = nets.PixelNet.from_recipe(recipe.as_dict())
    before = {k: v.clone() for k, v in net.state_dict().items()}
    cost = dagger.compute_cost(net, recipe, repeats=1, steps=2)
    assert all(torch.equal(before[k], v) for k, v in net.state_dict().items())
    assert cost["bound_steps_per_s"] == pytest.approx(
        1e6 / (cost["forward_us"] + cost["update_us"])
    )


def test_a_pixel_run_must_also_hold_distractors_and_full_to_have_its_time(run):
    ok = {"lost": 8, "episodes": 128}
    assert skill.holds_pixel_conditions({"distractors": ok, "full": ok})
    assert not skill.holds_pixel_conditions({"distractors": ok, "full": {**ok, "lost": 9}})
    assert skill.holds_pixel_conditions(
        {"full": {**ok, "lost": 9}, "distractors": ok}, ["distractors"]
    )
    out, _, _ = run
    tiny = dict(tracks=["circle:radius=0.6", "straight"], seeds=[0], duration_s=2.0)
    clean = skill.clean_suite().subset(**tiny)
    hard = skill.pixel_suite().subset(**tiny)
    easy = skill.time_to_skill(out, {"mean_abs_error_mm": 1e9}, sys.stdout, clean, hard)
    assert easy["tried"]
    for t in easy["tried"]:
        # full first; the next test only after the one before held, the clean test last
        assert "full" in t
        assert ("distractors" in t) == skill.holds_pixel_conditions(t, ["full"])
        assert ("lost" in t) == skill.holds_pixel_conditions(t)
        passed = "lost" in t and t["lost"] == 0
        assert passed == (t is easy["at"])
    if easy["at"] is not None:
        assert easy["time_to_skill_s"] == easy["at"]["wall_s"]


def test_the_training_bench_steps_the_pixel_loop_and_reports_its_share_of_the_bound(tmp_path):
    sys.path.insert(0, str(PERF))
    try:
        from bench_training import PixelPath
    finally:
        sys.path.remove(str(PERF))
    p = PixelPath(str(tmp_path))
    try:
        p.turn(0.2)
    finally:
        p.close()
    f = p.figures()
    assert p.done > 0 and p.done % (2 * p.recipe.num_envs) == 0
    assert f["pixel_bound_share"] == pytest.approx(
        f["pixel_steps_per_s"] / f["pixel_compute_bound_steps_per_s"]
    )
    assert "linefollow.learn.pixel (2 servers x 32 envs" in p.label()


def test_the_sweep_writes_each_choices_time_to_skill_per_seed(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            str(PERF / "sweep_pixel.py"),
            *("--out", str(tmp_path), "--choices", "40x30", "--seeds", "1"),
            *("--max-wall-s", "120", "--base", " ".join(TINY)),
            *("--skill-seeds", "1", "--skill-duration-s", "2"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    sweep = json.loads((tmp_path / "sweep.json").read_text())
    (row,) = sweep["rows"]
    assert row["choice"] == "40x30" and len(row["times_s"]) == 1
    (res,) = row["runs"]
    assert row["times_s"][0] == res["time_to_skill_s"] == row["median_s"] == row["worst_s"]
    summary = json.loads((tmp_path / "40x30-s0" / "summary.json").read_text())
    assert summary["recipe"]["env"]["width"] == 40  # the choice's flags reached the run
    md = (tmp_path / "sweep.md").read_text()
    assert "| 40x30 | `--frame 40,30` |" in md


def test_the_sweep_table_counts_a_run_never_skilled_as_the_slowest():
    sys.path.insert(0, str(PERF))
    try:
        import sweep_pixel
    finally:
        sys.path.remove(str(PERF))
    assert sweep_pixel.median_and_worst([60.0, None, 90.0]) == (90.0, None)
    assert sweep_pixel.median_and_worst([60.0, 70.0, 90.0]) == (70.0, 90.0)
    assert set(sweep_pixel.CHOICES) >= {"default", "40x30"} and sweep_pixel.CHOICES["default"] == []


def test_the_held_out_check_runs_the_model_at_its_time_to_skill_beside_section6_and_the_paper(run):
    out, _, _ = run
    tiny = dict(tracks=["circle:radius=0.38,clockwise=true"], seeds=[0], duration_s=2.0)
    suite = skill.held_out_suite().subset(**tiny)
    first = sorted((out / "checkpoints").glob("best-*.pt"))[0]
    at = {"run": str(out), "at": {"checkpoint": first.name}}
    never = {"run": str(out), "at": None}
    assert skill.skilled_model(at) == first
    assert skill.skilled_model(never) == out / "best.pt"
    h = skill.held_out([at, never], sys.stdout, suite)
    assert set(h["laws"]) == {"section6", "paper"}
    for row in h["runs"]:
        assert set(row) >= {"clean", "distractors"}
        assert row["clean_ratio_to_section6"] == pytest.approx(
            row["clean"]["mean_abs_error_mm"] / h["laws"]["section6"]["clean"]["mean_abs_error_mm"]
        )
    table = skill.held_out_table(h)
    assert table.count("\n") == 1 + 2 + 2  # the head, its rule, two models, two laws
    assert str(first) in table and "| paper |" in table
