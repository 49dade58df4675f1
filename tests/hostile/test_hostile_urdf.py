"""URDF intake: text is decoded before it is checked (a DOCTYPE hides in UTF-16 no more), every
number is finite and in range, and inertias obey the triangle inequality; one line each."""

from __future__ import annotations

import codecs

import pytest

from .conftest import DATA, PAPER_URDF, cli, refused

EVIL = ('<?xml version="1.0" encoding="{enc}"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<robot name="r"><link name="a">&x;</link></robot>')
LINK1_INERTIA = 'ixx="0.01" ixy="0" ixz="0" iyy="0.7" iyz="0" izz="0.7"'


@pytest.mark.parametrize("encoding, bom", [("utf-16", b""), ("utf-16-le", b""), ("utf-16-be", b""),
                                           ("utf-32", b""), ("utf-8", codecs.BOM_UTF8)],
                         ids=["utf16-bom", "utf16le-no-bom", "utf16be-no-bom", "utf32", "utf8-bom"])
def test_a_doctype_in_any_encoding_is_refused(tmp_path, encoding, bom):
    from cooppin.errors import URDFError
    from cooppin.model.urdf_intake import read_urdf

    path = tmp_path / "evil.urdf"
    path.write_bytes(bom + EVIL.format(enc=encoding.upper()).encode(encoding))
    with pytest.raises(URDFError, match="DOCTYPE or entity declarations is refused"):
        read_urdf(path, "a")


def test_a_utf16_doctype_on_the_command_line(tmp_path):
    path = tmp_path / "evil.urdf"
    path.write_bytes(EVIL.format(enc="UTF-16").encode("utf-16"))
    refused(cli("describe", path, "--frame", "a", cwd=tmp_path), str(path), "DOCTYPE")


def _variant(tmp_path, old, new, name="arm.urdf", encoding="utf-8"):
    text = PAPER_URDF.read_text()
    assert old in text
    path = tmp_path / name
    path.write_bytes(text.replace(old, new, 1).encode(encoding))
    return path


@pytest.mark.parametrize("old, new, needle", [
    (LINK1_INERTIA, 'ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.7"', "violate the triangle inequality"),
    (LINK1_INERTIA, 'ixx="0.5" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"', "violate the triangle inequality"),
    (LINK1_INERTIA, 'ixx="0.01" ixy="0" ixz="0" iyy="0.7" iyz="0" izz="inf"', "is not a finite number"),
    ('<mass value="1.0"/>', '<mass value="nan"/>', "<mass value='nan'> is not a finite number"),
    ('<mass value="1.0"/>', '<mass value="1e300"/>', "is out of range"),
    ('<mass value="1.0"/>', '<mass value="heavy"/>', "is not a number"),
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 nan"/>', "<axis xyz='0 0 nan'> is not a finite number"),
    ('<limit lower="-6.2832"', '<limit lower="-inf"', "<limit lower='-inf'> is not a finite number"),
], ids=["triangle-z", "triangle-x", "inf-inertia", "nan-mass", "huge-mass", "text-mass", "nan-axis", "inf-limit"])
def test_numbers_out_of_physics_are_refused(tmp_path, old, new, needle):
    from cooppin.errors import URDFError
    from cooppin.model.urdf_intake import read_urdf

    path = _variant(tmp_path, old, new)
    with pytest.raises(URDFError, match=None) as info:
        read_urdf(path, "ee", task_dim=3)
    assert needle in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)


def test_the_triangle_inequality_on_the_command_line(tmp_path):
    path = _variant(tmp_path, LINK1_INERTIA, 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.6"')
    refused(cli("simulate", "--urdf", path, "--duration", "0.1", cwd=tmp_path), str(path),
            "link 'link1'", "triangle inequality")


@pytest.mark.parametrize("write, needle", [
    (lambda p: p.write_bytes(PAPER_URDF.read_text().replace('<?xml version="1.0"?>',
                                                            '<?xml version="1.0" encoding="UTF-16"?>')
                             .encode("utf-16")), "utf-16 text; Pinocchio reads UTF-8 URDFs only"),
    (lambda p: p.write_bytes(PAPER_URDF.read_bytes().replace(b"planar_3r", b"planar\xff3r")),
     "not valid utf-8 text"),
    (lambda p: p.write_bytes(b'<?xml version="1.0" encoding="klingon"?><robot name="r"/>'), "unknown encoding"),
    (lambda p: p.write_bytes(b"<robot name='r'>\x00\x01\x02\x03\x04</robot>"), "NUL bytes"),
], ids=["utf16-clean", "bad-utf8", "unknown-encoding", "nul-bytes"])
def test_text_that_pinocchio_cannot_read(tmp_path, write, needle):
    path = tmp_path / "arm.urdf"
    write(path)
    refused(cli("describe", path, cwd=tmp_path), needle)


def test_a_declared_latin1_urdf_in_ascii_is_read(tmp_path):
    """An ASCII file that declares ISO-8859-1 is valid UTF-8 too: accepted, as before."""
    from cooppin.model.urdf_intake import read_urdf

    path = _variant(tmp_path, '<?xml version="1.0"?>', '<?xml version="1.0" encoding="ISO-8859-1"?>')
    assert read_urdf(path, "ee", task_dim=3).dof == 3


def test_every_shipped_urdf_passes_the_new_checks():
    from cooppin.model.robots import ERD_ROBOTS, erd_robots_dir, shipped_urdfs
    from cooppin.model.urdf_intake import read_urdf

    urdfs = shipped_urdfs()
    for path in (urdfs.values() if isinstance(urdfs, dict) else urdfs):
        read_urdf(path, None)
    for name in ("good_3r", "two_link"):
        read_urdf(DATA / f"{name}.urdf", "ee")
    root = erd_robots_dir()
    if root is not None:
        for name, (rel, frame) in ERD_ROBOTS.items():
            read_urdf(root / rel, frame or {"baxter": "left_gripper"}[name])  # a dual-arm robot: name the arm


@pytest.mark.parametrize("make, needle", [
    (lambda tmp: tmp, "not a regular file"),
    (lambda tmp: (tmp / "zero.urdf").symlink_to("/dev/zero") or tmp / "zero.urdf", "not a regular file"),
    (lambda tmp: (tmp / "empty.urdf").write_text("") or tmp / "empty.urdf", "file is empty"),
], ids=["folder", "device", "empty"])
def test_what_is_not_a_urdf_file(tmp_path, make, needle):
    refused(cli("describe", make(tmp_path), cwd=tmp_path), needle)


def test_a_urdf_with_thousands_of_tips_gives_a_bounded_line(tmp_path):
    """No end effector named and 3,000 tips: the count and the first few names, not 3,000 names."""
    links = "".join(f'<link name="tip_{i}"/><joint name="j{i}" type="fixed"><parent link="root"/>'
                    f'<child link="tip_{i}"/></joint>' for i in range(3_000))
    path = tmp_path / "many.urdf"
    path.write_text(f'<robot name="many"><link name="root"/>{links}</robot>')
    line = refused(cli("describe", path, cwd=tmp_path), "has 3000 tips (tip_0, tip_1,", "(3000 in all)",
                   "name one (--frame NAME)")
    assert len(line) < 400, len(line)


def test_thousands_of_unknown_keys_give_a_bounded_line(tmp_path):
    from .conftest import write_scenario

    path = write_scenario(tmp_path, {f"payload.{'x' * 200}{i}": 1.0 for i in range(5_000)})
    line = refused(cli("simulate", "--scenario", path, "--quiet", cwd=tmp_path), "unknown key(s)",
                   "(5000 in all)")
    assert len(line) < 1500, len(line)
