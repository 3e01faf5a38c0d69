"""The package's layers and no import upwards, bottom to top:

1. the env (the modules at the package's top: env, vector, the client, the server, config ...);
2. ``adapters/`` (the env handed to RL libraries) and ``evaluation/`` (suites, contenders);
3. ``learn/``: its shared modules (agent, tracks, runs, reward, nets, recipes, linear), then the
   learners (cem, ppo_sb3, ppo_torchrl, dagger), none importing another, then the tools that use
   the learners (commands, skill);
4. ``benchmark/``.

Read from the source (every import statement, at module level or inside a function), so the
modules that need torch are checked too, and at run time for the ones that import without it.
The shims of the old paths (``linefollow._deprecated.MOVED``) are imported by nothing here."""

import ast
import subprocess
import sys
from pathlib import Path

import linefollow
import pytest
from linefollow._deprecated import MOVED

PACKAGE = Path(linefollow.__file__).resolve().parent


def imported_modules(root: Path, path: Path) -> set[str]:
    """The absolute names of the linefollow modules that ``path`` (in the package at ``root``)
    imports, wherever in the module it does."""
    package = "linefollow." + ".".join(path.relative_to(root).parent.parts)
    package = package.rstrip(".")
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{a.name}" for a in node.names)
    return {n for n in names if n == "linefollow" or n.startswith("linefollow.")}


#: the learners: each is its algorithm plus calls into the shared modules
LEARNERS = ("cem", "ppo_sb3", "ppo_torchrl", "dagger")
#: what uses the learners (learn's top)
LEARNER_TOOLS = ("commands", "skill", "teacher", "driver")
#: what the learners share
SHARED = ("agent", "tracks", "runs", "watch", "reward", "nets", "recipes", "linear")
SHIMS = {name.rsplit(".", 1)[1] for name in MOVED if name.startswith("linefollow.learn.")}


def module_files(layer: str, root: Path = PACKAGE) -> list[Path]:
    """The layer's modules: a folder's ``*.py``, or ``""`` for the package's own top level."""
    return sorted((root / layer).glob("*.py") if layer else root.glob("*.py"))


def upward_imports(layer: str, forbidden: tuple[str, ...], root: Path = PACKAGE) -> list[str]:
    found = []
    for path in module_files(layer, root):
        for name in sorted(imported_modules(root, path)):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                found.append(f"{path.name} imports {name}")
    return found


def imports_of(path: Path, forbidden: tuple[str, ...]) -> list[str]:
    return sorted(
        n
        for n in imported_modules(PACKAGE, path)
        if any(n == f or n.startswith(f + ".") for f in forbidden)
    )


def test_learn_never_imports_the_benchmark():
    assert upward_imports("learn", ("linefollow.benchmark",)) == []


def test_evaluation_imports_neither_adapters_learn_nor_the_benchmark():
    above = ("linefollow.adapters", "linefollow.learn", "linefollow.benchmark")
    assert upward_imports("evaluation", above) == []


def test_the_adapters_import_neither_evaluation_learn_nor_the_benchmark():
    above = ("linefollow.evaluation", "linefollow.learn", "linefollow.benchmark")
    assert upward_imports("adapters", above) == []


def test_the_env_layer_imports_no_layer_above_it():
    above = ("linefollow.adapters", "linefollow.evaluation", "linefollow.learn")
    assert upward_imports("", (*above, "linefollow.benchmark")) == []


@pytest.mark.parametrize("learner", LEARNERS)
def test_no_learner_imports_another_learner_or_the_tools_above_them(learner):
    others = tuple(f"linefollow.learn.{m}" for m in (*LEARNERS, *LEARNER_TOOLS) if m != learner)
    assert imports_of(PACKAGE / "learn" / f"{learner}.py", others) == []


@pytest.mark.parametrize("shared", SHARED)
def test_the_shared_learn_modules_import_no_learner(shared):
    above = tuple(f"linefollow.learn.{m}" for m in (*LEARNERS, *LEARNER_TOOLS))
    assert imports_of(PACKAGE / "learn" / f"{shared}.py", above) == []


def test_every_learn_module_is_placed_in_a_layer():
    modules = {p.stem for p in module_files("learn")} - {"__init__"}
    assert modules == set(LEARNERS) | set(LEARNER_TOOLS) | set(SHARED) | SHIMS


def test_nothing_in_the_package_imports_an_old_path():
    found = [
        f"{path.relative_to(PACKAGE)} imports {name}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for name in imports_of(path, tuple(MOVED))
    ]
    assert found == []


def test_the_import_scan_sees_relative_imports_inside_functions(tmp_path):
    # the scan itself must catch what the old cycle looked like
    learn = tmp_path / "linefollow" / "learn"
    learn.mkdir(parents=True)
    (learn / "probe.py").write_text("def f():\n    from ..benchmark import run_benchmark\n")
    (learn / "fine.py").write_text("from ..evaluation import run_suite\nimport numpy\n")
    assert upward_imports("learn", ("linefollow.benchmark",), tmp_path / "linefollow") == [
        "probe.py imports linefollow.benchmark",
        "probe.py imports linefollow.benchmark.run_benchmark",
    ]


def test_importing_the_torch_free_modules_loads_no_benchmark_module_and_no_torch():
    code = (
        "import sys\n"
        "import linefollow.learn.cem, linefollow.learn.linear, linefollow.learn.agent\n"
        "import linefollow.learn.tracks, linefollow.learn.runs, linefollow.learn.recipes\n"
        "import linefollow.learn.reward, linefollow.learn.commands\n"
        "import linefollow.adapters._batch, linefollow.adapters._sb3_steps\n"
        "import linefollow.adapters._rllib_env, linefollow.evaluation\n"
        "print(sorted(m for m in sys.modules if m.startswith('linefollow.benchmark')"
        " or m.split('.')[0] in ('torch', 'torchrl', 'stable_baselines3', 'ray')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(PACKAGE.parent), "PATH": "/usr/bin:/bin"},
    )
    assert out.stdout.strip() == "[]", out.stdout


def test_viz_imports_only_the_env_layer():
    # linefollow.viz (videos, viewers) sits on the env: nothing above it, so any layer may use it
    above = (
        "linefollow.adapters",
        "linefollow.evaluation",
        "linefollow.learn",
        "linefollow.benchmark",
    )
    assert upward_imports("viz", above) == []
