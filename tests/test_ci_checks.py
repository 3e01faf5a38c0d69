"""The CI checks of scripts/: the Rust minimum version against the locked dependencies."""

import importlib.util

from conftest import ROOT

spec = importlib.util.spec_from_file_location("check_msrv", ROOT / "scripts" / "check_msrv.py")
check_msrv = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check_msrv)


def _metadata(ours, deps):
    members = [f"path+file:///ws/{n}#0.1.0" for n in ("protocol", "sim-server")]
    packages = [
        {"id": m, "name": m.split("/")[-1].split("#")[0], "version": "0.1.0", "rust_version": ours}
        for m in members
    ]
    packages += [
        {"id": f"registry+{n}@{v}", "name": n, "version": v, "rust_version": rv}
        for n, v, rv in deps
    ]
    return {"workspace_members": members, "packages": packages}


def test_a_dependency_newer_than_the_declared_rust_version_fails_naming_it():
    ok, report = check_msrv.check(
        _metadata(
            "1.80",
            [("iceoryx2", "0.10.0", "1.89"), ("serde", "1.0.0", "1.61"), ("old", "1.0.0", None)],
        )
    )
    assert not ok
    assert (
        "iceoryx2 0.10.0 needs 1.89.0" in report and "serde" not in report and "to 1.89.0" in report
    )


def test_a_declared_rust_version_covering_every_dependency_passes():
    ok, report = check_msrv.check(
        _metadata("1.89", [("iceoryx2", "0.10.0", "1.89.0"), ("serde", "1.0.0", "1.61")])
    )
    assert ok and "1.89" in report and "iceoryx2 0.10.0" in report


def test_members_without_a_rust_version_fail():
    ok, report = check_msrv.check(_metadata(None, [("serde", "1.0.0", "1.61")]))
    assert not ok and "protocol" in report and "sim-server" in report


def test_the_workspace_declares_what_its_lock_file_needs():
    assert check_msrv.main(["check_msrv.py"]) == 0


def test_the_python_floor_check_expands_the_packages_own_extras(tmp_path):
    # `test = [..., "linefollow[bench]"]` names an extra of this package, which no index serves:
    # the check must resolve the extra's own requirements instead (it failed CI before).
    spec = importlib.util.spec_from_file_location(
        "check_python_floor", ROOT / "scripts" / "check_python_floor.py"
    )
    floor = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(floor)
    pyproject = tmp_path / "pyproject.toml"
    pyproject.write_text(
        '[project]\nname = "linefollow"\nrequires-python = ">=3.10"\ndependencies = ["numpy"]\n'
        '[project.optional-dependencies]\ntest = ["pytest", "linefollow[bench,plots]"]\nbench = '
        '["tqdm"]\nplots = ["matplotlib"]\n'
    )
    version, reqs = floor.floor_and_requirements(pyproject)
    assert version == (3, 10)
    assert reqs == ["numpy", "pytest", "tqdm", "matplotlib"]
