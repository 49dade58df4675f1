"""Small things that were measured: the docs' extras and API page, a taken --port, the smoke report's cells."""

import re
import socket
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import cooppin

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_name_only_extras_that_exist():
    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    for page in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]:
        for name in re.findall(r"`(\w+)` extra", page.read_text()):
            assert name in extras, f"{page.name} names a `{name}` extra; pyproject.toml has {sorted(extras)}"


def test_the_api_page_has_no_rst_markers_nor_pointers_to_docstrings_it_does_not_show():
    """docs/api.md renders cooppin's docstring and each exported name's: none may send the reader elsewhere."""
    texts = {"cooppin": cooppin.__doc__}
    for name in cooppin.__all__:
        obj = getattr(cooppin, name)
        if callable(obj) or isinstance(obj, type):
            texts[name] = obj.__doc__ or ""
            for attr in vars(obj).values() if isinstance(obj, type) else ():
                texts[f"{name}.{getattr(attr, '__name__', '')}"] = getattr(attr, "__doc__", "") or ""
    for name, text in texts.items():
        assert "see the module docstring" not in text, name
        assert not re.search(r"\w::\s*$", text, re.M), f"{name}: an RST '::' shows on the API page"


def test_a_taken_meshcat_port_is_refused_before_anything_is_simulated(tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run([sys.executable, "-m", "cooppin", "simulate", "--meshcat", "--port", str(port),
                               "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"cooppin: error: --port {port}: port {port} on 127.0.0.1 is in use by another "
                                   "program (Address already in use); choose another --port, or leave it out for "
                                   "the first free one")
    assert proc.stdout == "" and not (tmp_path / "run").exists()  # nothing simulated, nothing written


@pytest.fixture()
def bins():
    """A factor whose nominal value (1) is its lowest bin, failing already there (the smoke study's PID)."""
    return [{"low": v, "high": v, "n": 2, "median_rms": rms, "failed": fail}
            for v, rms, fail in ((1.0, float("inf"), 0.5), (4.0, float("inf"), 0.5))]


def test_the_smoke_reports_cells_say_what_happened_not_at_nominal_everywhere(bins):
    from cooppin.study.report import _where, breaking_points

    br = breaking_points(bins, 1.0, threshold=0.01, fail_share=0.25)
    nb = br["nominal_bin"]
    cells = {(side, what): _where(br[side][what], side, nb, br[side]["tried"])
             for side in ("below", "above") for what in ("rms", "fail")}
    assert cells[("below", "rms")] == cells[("below", "fail")] == "none tried below"
    assert cells[("above", "rms")] == "already at nominal (1, others varied)"
    healthy = [dict(b, median_rms=0.001, failed=0.0) for b in bins[:1]] + bins[1:]
    br = breaking_points(healthy, 1.0, threshold=0.01, fail_share=0.25)
    assert _where(br["above"]["rms"], "above", br["nominal_bin"], br["above"]["tried"]) == ">= 4"
