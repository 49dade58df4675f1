"""The package ships what it needs (subpackages, URDFs) when installed non-editable."""

from __future__ import annotations

import tomllib
from pathlib import Path

from conftest import REPO


def test_pyproject_lists_every_subpackage():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.relative_to(REPO).parts[:-1])
        for p in (REPO / "cooppin").rglob("__init__.py")
    }
    assert found <= listed, f"subpackages missing from pyproject.toml: {sorted(found - listed)}"
    mapped = config["tool"]["setuptools"]["package-dir"]
    assert all((REPO / folder).is_dir() for folder in mapped.values())


def test_shipped_urdfs_resolve():
    from cooppin.resources import shipped_urdfs

    urdfs = shipped_urdfs()
    assert "planar_3r" in urdfs
    assert Path(urdfs["planar_3r"]).read_text() == (REPO / "urdf" / "planar_3r.urdf").read_text()


def test_non_editable_install_finds_its_files(tmp_path):
    """Build a wheel, install it into a bare folder, and load the paper scenario from there."""
    import os
    import subprocess
    import sys

    wheels = tmp_path / "wheels"
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                            "-w", str(wheels), str(REPO)], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-2000:]
    target = tmp_path / "site"
    wheel = next(wheels.glob("cooppin-*.whl"))
    inst = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
                           str(wheel)], capture_output=True, text=True, timeout=300)
    assert inst.returncode == 0, inst.stderr[-2000:]
    code = ("import cooppin, pathlib; from cooppin.resources import shipped_urdfs, shipped_scenarios;"
            "from cooppin.scenario import load_scenario; print(pathlib.Path(cooppin.__file__).parent);"
            "print(sorted(shipped_urdfs())); print(sorted(shipped_scenarios())); print(load_scenario('paper').name)")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(target)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert lines[0].startswith(str(target))  # the installed copy, not the source tree
    assert "planar_3r" in lines[1] and "paper" in lines[2] and lines[3] == "paper"
