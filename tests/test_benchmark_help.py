"""The benchmark command's ``--help`` is built from the registry of named policies, and
``--list`` prints the suite as a table."""

import pytest
from linefollow.benchmark import __main__ as bench_cli
from linefollow.evaluation import contenders
from linefollow.evaluation.contenders import Contender
from linefollow.evaluation.suite import CONDITIONS, DEFAULT_SUITE


def help_text(capsys):
    with pytest.raises(SystemExit) as done:
        bench_cli.parse_args(["--help"])
    assert done.value.code == 0
    return capsys.readouterr().out


def test_help_names_every_registered_policy_and_the_whole_default_set(capsys):
    text = " ".join(help_text(capsys).split())  # argparse wraps the option's help
    for name in contenders.NAMED:
        assert name in text, name
    defaults = "default: kz, section6, paper, paper-exact, models/pixel_agent.pt where torch"
    assert defaults in text


def test_every_default_policy_is_a_registered_name():
    assert set(bench_cli.DEFAULT_NAMED) <= set(contenders.NAMED)


def test_a_policy_joining_the_registry_appears_in_help(capsys, monkeypatch):
    def newcomer():
        return Contender("newcomer", lambda envs: None, {"law": "a law no one wrote yet"})

    monkeypatch.setitem(contenders.NAMED, "newcomer", newcomer)
    text = help_text(capsys)
    assert "newcomer" in " ".join(text.split("  --policy POLICY")[1].split("--out")[0].split())
    rows = [line for line in text.splitlines() if "a law no one wrote yet" in line]
    # one column of names, as wide as the longest registered one
    width = max(len(name) for name in contenders.NAMED)
    assert rows == [f"   {'newcomer':<{width}}  a law no one wrote yet"], rows


def test_help_marks_the_default_set_among_the_policies(capsys):
    rows = help_text(capsys).split("policies (--policy NAME; * in the default set):\n")[1]
    marked = {line.split()[0][1:] for line in rows.splitlines() if line.startswith("  *")}
    assert marked == set(bench_cli.DEFAULT_NAMED)


def test_list_prints_one_row_per_condition_and_every_track(capsys):
    assert bench_cli.main(["--list"]) == 0
    out = capsys.readouterr().out
    assert "{'name'" not in out and "(('" not in out  # no Python reprs of the dataclasses
    lines = out.splitlines()
    assert lines[0] == "suite v3: 16 tracks x 8 seeds x 8 conditions"
    for condition in CONDITIONS:
        row = [line for line in lines if line.split(" ")[0] == condition.name]
        assert len(row) == 1, condition.name
        assert row[0].split(None, 1)[1].startswith(condition.note.split()[0])
    flat = " ".join(out.split())
    for case in DEFAULT_SUITE.tracks:
        assert f"{case.track}," in flat or f"{case.track} " in flat, case.track
    assert "[line: gap_rate_per_m=1.0, gap_length_m=0.1]" in flat
    assert max(len(line) for line in lines) <= 100
