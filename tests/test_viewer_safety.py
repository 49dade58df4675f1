"""What the viewer refuses: meshes from outside a URDF's folder and packages, meshes that do not load,
ports out of range or taken. Each refusal is one stderr line and exit code 2, before anything is simulated."""

from __future__ import annotations

import shutil
import socket
from pathlib import Path

import pytest
from conftest import REPO, run_cli

URDF = (REPO / "urdf" / "planar_3r.urdf").read_text()
TRIANGLE = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n"


def assert_one_line_refusal(proc, *needles: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert "ISE" not in proc.stdout  # nothing was simulated
    return lines[0]


def robot_with_mesh(folder: Path, mesh: str) -> Path:
    """The paper's arm with one extra visual: the mesh file ``mesh`` (relative to the URDF)."""
    folder.mkdir(parents=True, exist_ok=True)
    urdf = folder / "arm.urdf"
    urdf.write_text(URDF.replace('<link name="link1">', '<link name="link1">\n    <visual><geometry>'
                                 f'<mesh filename="{mesh}"/></geometry></visual>', 1))
    return urdf


def test_a_mesh_outside_the_urdf_folder_is_refused(tmp_path):
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "secret.obj").write_text(TRIANGLE)
    urdf = robot_with_mesh(tmp_path / "robot", "../outside/secret.obj")
    page = tmp_path / "page.html"
    proc = run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--html", str(page))
    assert_one_line_refusal(proc, "secret.obj", "outside the URDF's folder", "--allow-mesh-dir")
    assert not page.exists()
    # Allowed on purpose, it is embedded.
    proc = run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--html", str(page), "--quiet",
                   "--allow-mesh-dir", str(tmp_path / "outside"))
    assert proc.returncode == 0, proc.stderr
    assert page.stat().st_size > 100_000


def test_a_mesh_inside_the_urdf_folder_is_embedded(tmp_path):
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    (tmp_path / "robot" / "meshes" / "part.obj").write_text(TRIANGLE)
    urdf = robot_with_mesh(tmp_path / "robot", "meshes/part.obj")
    proc = run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--html", str(tmp_path / "p.html"),
                   "--quiet")
    assert proc.returncode == 0, proc.stderr


def test_a_package_mesh_is_embedded_but_not_one_that_climbs_out_of_it(tmp_path):
    """example-robot-data's UR5 names its meshes package://example-robot-data/...: inside the package, allowed.
    A package:// name that climbs out of its package is not."""
    from types import SimpleNamespace

    from cooppin.model import Arm
    from cooppin.viz.meshes import check_meshes, mesh_roots

    arm = Arm("ur5", task="spatial", name="ur5")
    roots = mesh_roots(arm)
    assert any(r.name == "example-robot-data" for r in roots), roots
    files = check_meshes(SimpleNamespace(arms=[arm]))
    assert files and all(any(f.is_relative_to(r) for r in roots) for f in files)
    assert not any(f.is_relative_to(Path(arm.source.urdf).resolve().parent) for f in files)  # ../meshes

    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "secret.obj").write_text(TRIANGLE)
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    urdf = robot_with_mesh(tmp_path / "robot", "package://meshes/../../outside/secret.obj")
    proc = run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--html", str(tmp_path / "p.html"))
    assert_one_line_refusal(proc, "secret.obj", "--allow-mesh-dir")


def test_a_mesh_that_is_missing_or_unreadable_is_one_line(tmp_path):
    urdf = robot_with_mesh(tmp_path / "robot", "missing.obj")
    assert_one_line_refusal(run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--html",
                                    str(tmp_path / "p.html")), "missing.obj", "could not be found")
    (tmp_path / "robot2").mkdir()
    (tmp_path / "robot2" / "broken.stl").write_bytes(b"\x00\x01 not a mesh at all")
    urdf = robot_with_mesh(tmp_path / "robot2", "broken.stl")
    assert_one_line_refusal(run_cli("simulate", "--urdf", str(urdf), "--duration", "0.1", "--meshcat"),
                            "broken.stl", "cannot be read")


@pytest.mark.parametrize("port", ["99999", "0", "-1", "http"])
def test_a_port_out_of_range_is_one_line(port):
    proc = run_cli("simulate", "--meshcat", "--duration", "0.1", "--port", port)
    assert_one_line_refusal(proc, "--port", "1-65535")


def test_a_taken_port_is_named(tmp_path):
    record = tmp_path / "run"
    assert run_cli("simulate", "--duration", "0.1", "--out", str(record), "--quiet").returncode == 0
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = run_cli("simulate", "--replay", str(record), "--port", str(port))
    line = assert_one_line_refusal(proc, f"port {port}", "in use")
    assert "choose another --port" in line  # refused before any viewer is started


def test_live_and_at_options_are_checked(tmp_path):
    assert_one_line_refusal(run_cli("simulate", "--live", "--replay", str(tmp_path)), "--live")
    assert_one_line_refusal(run_cli("simulate", "--html", str(tmp_path / "p.html"), "--duration", "0.2", "--at",
                                    "5"), "--at 5", "past the end")
    assert_one_line_refusal(run_cli("simulate", "--html", str(tmp_path / "p.html"), "--at", "-1"), "--at")


def test_replay_at_writes_a_page_paused_there(tmp_path):
    record = tmp_path / "run"
    assert run_cli("simulate", "--duration", "0.5", "--out", str(record), "--quiet").returncode == 0
    page = tmp_path / "page.html"
    proc = run_cli("simulate", "--replay", str(record), "--html", str(page), "--at", "0.25", "--hide", "plots")
    assert proc.returncode == 0, proc.stderr
    text = page.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text and "cooppin.start()" in text
    shutil.rmtree(record)
