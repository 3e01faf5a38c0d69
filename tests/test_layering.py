"""The package's layers: evaluation below learn below benchmark, and no import upwards.

Read from the source (every import statement, at module level or inside a function), so the
modules that need torch are checked too, and at run time for the ones that import without it."""

import ast
import subprocess
import sys
from pathlib import Path

import linefollow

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


def upward_imports(layer: str, forbidden: tuple[str, ...], root: Path = PACKAGE) -> list[str]:
    found = []
    for path in sorted((root / layer).glob("*.py")):
        for name in sorted(imported_modules(root, path)):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                found.append(f"{path.name} imports {name}")
    return found


def test_learn_never_imports_the_benchmark():
    assert upward_imports("learn", ("linefollow.benchmark",)) == []


def test_evaluation_imports_neither_learn_nor_the_benchmark():
    assert upward_imports("evaluation", ("linefollow.learn", "linefollow.benchmark")) == []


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


def test_importing_the_torch_free_learners_loads_no_benchmark_module():
    code = (
        "import sys\n"
        "import linefollow.learn.cem, linefollow.learn.linear, linefollow.learn.ppo_core\n"
        "import linefollow.evaluation\n"
        "print(sorted(m for m in sys.modules if m.startswith('linefollow.benchmark')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(PACKAGE.parent), "PATH": "/usr/bin:/bin"},
    )
    assert out.stdout.strip() == "[]", out.stdout
