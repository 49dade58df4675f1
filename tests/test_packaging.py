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
