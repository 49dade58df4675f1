"""The arms' meshes: which files the viewer may embed, whether they load, and COLLADA redraw.

A page embeds every mesh an arm's URDF names (``--html`` writes their bytes
into the file). :func:`check_meshes` allows only meshes inside the URDF's own
folder tree or inside a ROS package the URDF names (``package://NAME/...``,
the folder ``NAME`` found in the arm's package folders), plus the folders
given with ``--allow-mesh-dir``; a mesh elsewhere (``../outside/secret.obj``),
a mesh that cannot be found and one that cannot be read are each one error
line, raised before anything is simulated or drawn.

COLLADA meshes are redrawn from their triangles (:func:`redraw_collada_meshes`),
because meshcat's viewer loses parts of multi-material ones.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from cooppin.errors import InputError
from cooppin.model.arm import Arm
from cooppin.model.robots import erd_share_dir
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.geometry import Visualizer, color, mc

_VISUALS: weakref.WeakKeyDictionary[Arm, dict[tuple[bool, tuple[str, ...]], pin.GeometryModel]] = \
    weakref.WeakKeyDictionary()


def shared_robot(arm: Arm, system: CooperativeSystem | None) -> tuple[bool, tuple[str, ...]]:
    """How ``arm`` is drawn beside the other arms of one robot (arms of one URDF at one base).

    The first such arm draws the robot's locked rest (torso, head) once; each arm hides
    the bodies its siblings move, which they draw themselves.

    Args:
        arm: The arm.
        system: The cooperative system it belongs to (None: the arm alone).

    Returns:
        (static: whether the arm draws the locked rest, hide: URDF joint names of its siblings' chains).
    """
    if system is None:
        return True, ()
    key = (Path(arm.source.urdf).resolve(), arm.base.homogeneous.round(12).tobytes())
    group = [a for a in system.arms
             if (Path(a.source.urdf).resolve(), a.base.homogeneous.round(12).tobytes()) == key]
    if len(group) < 2:
        return True, ()
    hide = tuple(j.name for a in group if a is not arm for j in a.info.actuated_joints)
    return group[0] is arm, hide


def visual_model(arm: Arm, system: CooperativeSystem | None = None) -> pin.GeometryModel:
    """The arm's visual geometry (built once per arm; Pinocchio reads the meshes).

    With the ``system``, an arm that shares its robot with others draws only its own part
    (:func:`shared_robot`).

    Args:
        arm: The arm.
        system: The cooperative system it belongs to (None: the arm alone).

    Raises:
        InputError: If a mesh the URDF names cannot be found (one line).
    """
    static, hide = shared_robot(arm, system)
    models = _VISUALS.setdefault(arm, {})
    model = models.get((static, hide))
    if model is None:
        try:
            model = arm.visual_model(static=static, hide_joints=hide)
        except ValueError as exc:  # Pinocchio: "Mesh X could not be found.", or its mesh reader's complaint
            text = " ".join(str(exc).split()).rstrip(".")
            if "could not be found" not in text:
                text = f"a mesh cannot be read ({text})"
            raise InputError(f"arm {arm.name}: {arm.source.urdf}: {text}") from None
        models[(static, hide)] = model
    return model


def mesh_roots(arm: Arm) -> list[Path]:
    """Folders the arm's meshes may come from: the URDF's folder, and each ROS package it names.

    A package ``package://NAME/...`` counts when it is found where Pinocchio looks
    (:func:`cooppin.model.robots.package_dirs`) and is an ancestor folder of the URDF
    (the URDF lies in its package) or lies in example-robot-data's ``share`` folder.

    Args:
        arm: The arm.
    """
    urdf = Path(arm.source.urdf).resolve()
    share = erd_share_dir()
    share = None if share is None else share.resolve()
    roots = [urdf.parent]
    for uri in getattr(arm.info, "meshes", ()):
        if not uri.startswith("package://"):
            continue
        package = uri[len("package://"):].split("/", 1)[0]
        if not package or package in (".", "..") or "\\" in package:
            continue
        for folder in arm.source.package_dirs:
            candidate = (Path(folder) / package).resolve()
            if candidate.is_dir():  # the folder Pinocchio takes the package from
                if candidate in urdf.parents or (share is not None and candidate.parent == share):
                    roots.append(candidate)
                break
    return list(dict.fromkeys(roots))


def _inside(path: Path, roots: Iterable[Path]) -> bool:
    return any(path == root or path.is_relative_to(root) for root in roots)


def check_meshes(system: CooperativeSystem, allow_dirs: Sequence[str | Path] = ()) -> list[Path]:
    """Check every visual mesh of the system's arms before it is embedded in a page.

    Args:
        system: The cooperative system.
        allow_dirs: More folders meshes may come from (``--allow-mesh-dir``).

    Returns:
        The mesh files the viewer will embed.

    Raises:
        InputError: For a mesh that cannot be found, lies outside the allowed
            folders, or cannot be read as a mesh (one line naming it).
    """
    extra = []
    for folder in allow_dirs:
        path = Path(folder).expanduser()
        if not path.is_dir():
            raise InputError(f"--allow-mesh-dir {folder}: not a folder")
        extra.append(path.resolve())
    files = []
    for arm in system.arms:
        roots = mesh_roots(arm) + extra
        for obj in visual_model(arm, system).geometryObjects:
            name = str(obj.meshPath)
            if not name or name.isupper() and "/" not in name and "\\" not in name:
                continue  # a primitive (BOX, CYLINDER, ...) has no file
            path = Path(name).resolve()
            if not _inside(path, roots):
                raise InputError(
                    f"arm {arm.name}: mesh {name} lies outside the URDF's folder and the packages it names; "
                    f"pass --allow-mesh-dir {path.parent} to embed it")
            _check_loads(arm.name, path)
            files.append(path)
    return list(dict.fromkeys(files))


def _check_loads(arm: str, path: Path) -> None:
    if not path.is_file():
        raise InputError(f"arm {arm}: mesh {path} is not a file")
    if path.suffix.lower() == ".dae":
        if not collada_parts(str(path)):
            raise InputError(f"arm {arm}: mesh {path} cannot be read as COLLADA")
        return
    try:
        import trimesh

        mesh = trimesh.load(str(path), force="mesh")
        ok = len(getattr(mesh, "faces", ())) > 0
    except Exception:  # any parser error of any format
        ok = False
    if not ok:
        raise InputError(f"arm {arm}: mesh {path} cannot be read as a mesh (no triangles)")


@functools.lru_cache(maxsize=64)
def collada_parts(path: str) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, ...] | None], ...]:
    """The triangle meshes of a COLLADA file, one per material, with their colours.

    Returns:
        A tuple of (vertices N x 3, vertex normals N x 3, faces M x 3, RGBA in
        [0, 1] or None), in the file's frame; empty if the file cannot be read.
    """
    try:
        import trimesh

        scene = trimesh.load(path, force="scene")
        meshes = scene.dump()  # type: ignore[attr-defined]  # force="scene" returns a Scene; trimesh types a Geometry
    except Exception:  # trimesh or pycollada missing, or a file they cannot read
        return ()
    parts = []
    for mesh in meshes:
        if len(mesh.faces) == 0:
            continue
        material = getattr(mesh.visual, "material", None)
        rgba = getattr(material, "main_color", None) if material is not None else None
        parts.append((np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.vertex_normals, dtype=np.float32),
                      np.asarray(mesh.faces, dtype=np.uint32),
                      None if rgba is None else tuple(float(c) / 255.0 for c in rgba)))
    return tuple(parts)


def redraw_collada_meshes(vis: Visualizer, viz: Any) -> None:
    """Replace the COLLADA (.dae) meshes Pinocchio's MeshcatVisualizer loaded.

    meshcat 0.3.2's viewer merges a COLLADA file into one geometry and loses
    the per-material groups, so multi-material meshes (example-robot-data's
    UR arms) show only some of their parts. Each material's triangles are
    sent here as their own mesh (position, normal, index) with its colour,
    under the node Pinocchio places; a URDF colour, when given, wins.

    Args:
        vis: The meshcat visualizer the arm is drawn in.
        viz: Pinocchio's ``MeshcatVisualizer`` of the arm (its visual model and node names).
    """
    m = mc()
    for obj in viz.visual_model.geometryObjects:
        if not str(obj.meshPath).lower().endswith(".dae"):
            continue
        parts = collada_parts(str(obj.meshPath))
        if not parts:
            continue
        node = vis[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)]
        for k, (vertices, normals, faces, rgba) in enumerate(parts):
            if obj.overrideMaterial or rgba is None:
                rgba = tuple(float(c) for c in obj.meshColor)
            material = m.g.MeshLambertMaterial(color=color(rgba), opacity=float(rgba[3]))
            (node if k == 0 else node[f"part{k}"]).set_object(m.MeshWithNormals(vertices, normals, faces), material)
