"""A URDF file read safely: its size, its text encoding, hardened XML, numbers in range, then yourdfpy.

The first half of the URDF intake (:mod:`cooppin.model.urdf_intake` reads the arm's chain from
what :func:`load_urdf` returns). Every refusal is a one-line :class:`~cooppin.errors.URDFError`
naming the file: the file is missing, irregular, empty or larger than :data:`MAX_URDF_BYTES`; it
is not text in the encoding it declares, or not UTF-8 (the only encoding Pinocchio reads); its
XML is malformed or declares a DOCTYPE or entities (refused, never expanded); a number is not
finite or out of range (:data:`MAX_LENGTH`, :data:`MAX_ANGLE`, :data:`MAX_MASS`); or yourdfpy
finds it is not a valid URDF.
"""

from __future__ import annotations

import codecs
import logging
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING

from cooppin.errors import URDFError

if TYPE_CHECKING:
    import yourdfpy
    from lxml import etree

_UNSAFE_XML = re.compile(r"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
_DECLARED = re.compile(rb"""^\s*<\?xml[^>]*?encoding\s*=\s*["']([A-Za-z0-9._:-]+)["']""")
#: Largest length [m] (origins, geometry sizes), angle [rad] (rpy), mass [kg] and inertia [kg m^2]
#: a URDF may give.
MAX_LENGTH = 1e3
MAX_ANGLE = 1e3
MAX_MASS = 1e6

#: element -> numeric attributes, each with its largest magnitude (None: finite only).
_NUMERIC: dict[str, dict[str, float | None]] = {
    "origin": {"xyz": MAX_LENGTH, "rpy": MAX_ANGLE},
    "axis": {"xyz": None},
    "mass": {"value": MAX_MASS},
    "inertia": {k: MAX_MASS for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "limit": {"lower": None, "upper": None, "effort": None, "velocity": None},
    "dynamics": {"damping": None, "friction": None},
    "safety_controller": {"soft_lower_limit": None, "soft_upper_limit": None, "k_position": None,
                          "k_velocity": None},
    "calibration": {"rising": None, "falling": None},
    "mimic": {"multiplier": None, "offset": None},
    "box": {"size": MAX_LENGTH},
    "cylinder": {"radius": MAX_LENGTH, "length": MAX_LENGTH},
    "capsule": {"radius": MAX_LENGTH, "length": MAX_LENGTH},
    "sphere": {"radius": MAX_LENGTH},
    "mesh": {"scale": MAX_MASS},
    "color": {"rgba": None},
}
#: Largest URDF file cooppin reads, in bytes (a URDF is text; meshes are separate).
MAX_URDF_BYTES = 16 * 1024 * 1024


def _read_bytes(path: Path) -> bytes:
    """The file's bytes, refusing a missing, irregular, empty or oversized file."""
    if not path.exists():
        raise URDFError(path, "file not found")
    if not path.is_file():
        raise URDFError(path, "not a regular file")
    size = path.stat().st_size
    if size == 0:
        raise URDFError(path, "file is empty")
    if size > MAX_URDF_BYTES:
        raise URDFError(path, f"file is {size} bytes, larger than the {MAX_URDF_BYTES} accepted")
    return path.read_bytes()


def _parse(path: Path, raw: bytes) -> yourdfpy.URDF:
    """Decode and check the text, parse it with a hardened lxml parser, then hand the tree to yourdfpy."""
    import yourdfpy
    from lxml import etree

    text, encoding = _decode(path, raw)
    if _UNSAFE_XML.search(text):
        raise URDFError(path, "XML with a DOCTYPE or entity declarations is refused (not expanded)")
    if encoding not in ("utf-8", "ascii"):
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError:
            raise URDFError(path, f"the file is {encoding} text; Pinocchio reads UTF-8 URDFs only") from None
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, remove_comments=True
    )
    try:
        root = etree.fromstring(raw, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(path, f"malformed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(path, f"root element is <{root.tag}>, not <robot>")
    _check_numbers(path, root)
    # yourdfpy logs problems (e.g. a joint naming an unknown link) instead of
    # raising; capture them so they become errors rather than console noise.
    records: list[logging.LogRecord] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = _Collect(level=logging.WARNING)
    ylog = logging.getLogger("yourdfpy")
    old_propagate = ylog.propagate
    ylog.addHandler(handler)
    ylog.propagate = False
    try:
        robot = yourdfpy.URDF._parse_robot(xml_element=root)
        urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises assorted types on bad content
        raise URDFError(path, f"not a valid URDF: {type(exc).__name__}: {exc}") from None
    finally:
        ylog.removeHandler(handler)
        ylog.propagate = old_propagate
    if records:
        raise URDFError(path, f"not a valid URDF: {records[0].getMessage()}")
    return urdf


def _decode(path: Path, raw: bytes) -> tuple[str, str]:
    """The file's text and its encoding's name.

    The encoding is a byte-order mark's, that of the byte pattern of ``<?`` in a 16- or 32-bit
    encoding (XML 1.0, appendix F), or the XML declaration's ``encoding``; else UTF-8.
    """
    boms = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
            (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"))
    patterns = ((b"\x00\x00\x00<", "utf-32-be"), (b"<\x00\x00\x00", "utf-32-le"), (b"\x00<\x00?", "utf-16-be"),
                (b"<\x00?\x00", "utf-16-le"))
    encoding = next((name for bom, name in boms if raw.startswith(bom)), None)
    if encoding is None:
        encoding = next((name for head, name in patterns if raw.startswith(head)), None)
    if encoding is None and b"\x00" in raw[:4096]:
        even, odd = raw[0:4096:2], raw[1:4096:2]
        encoding = "utf-16-le" if odd.count(0) > len(odd) // 2 else "utf-16-be" if even.count(0) > len(even) // 2 \
            else None
        if encoding is None:
            raise URDFError(path, "the file holds NUL bytes: not XML text")
    if encoding is None:
        declared = _DECLARED.match(raw)
        encoding = declared.group(1).decode("ascii").lower() if declared else "utf-8"
        try:
            encoding = codecs.lookup(encoding).name
        except LookupError:
            raise URDFError(path, f"the XML declaration names an unknown encoding {encoding!r}") from None
        encoding = "ascii" if encoding == "ascii" else "utf-8" if encoding in ("utf-8", "utf-8-sig") else encoding
    try:
        return raw.decode(encoding), encoding.replace("-sig", "")
    except (UnicodeDecodeError, LookupError) as exc:
        where = f" (byte {exc.start})" if isinstance(exc, UnicodeDecodeError) else ""
        raise URDFError(path, f"the file is not valid {encoding} text{where}") from None


def _owner(element: etree._Element) -> str:
    """``link 'l1'`` or ``joint 'j2'``: where an element sits, for messages."""
    node = element
    while node is not None:
        if node.tag in ("link", "joint") and node.get("name") is not None:
            return f"{node.tag} {node.get('name')!r}"
        node = node.getparent()
    return "the robot"


def _check_numbers(path: Path, root: etree._Element) -> None:
    """Every numeric attribute of the elements cooppin and Pinocchio read: finite, and in range."""
    for element in root.iter():
        attrs = _NUMERIC.get(element.tag) if isinstance(element.tag, str) else None
        if not attrs:
            continue
        for name, limit in attrs.items():
            text = element.get(name)
            if text is None:
                continue
            where = f"{_owner(element)}: <{element.tag} {name}={text[:60]!r}>"
            try:
                values = [float(v) for v in text.split()]
            except ValueError:
                raise URDFError(path, f"{where} is not a number") from None
            if not all(math.isfinite(v) for v in values):
                raise URDFError(path, f"{where} is not a finite number")
            if limit is not None and any(abs(v) > limit for v in values):
                raise URDFError(path, f"{where} is out of range (|value| <= {limit:g})")


def load_urdf(path: Path) -> yourdfpy.URDF:
    """The URDF at ``path`` as yourdfpy reads it (no scene graph, no meshes), after every check above.

    Raises:
        URDFError: Naming the file and the first problem found.
    """
    return _parse(path, _read_bytes(path))
