"""Viewing: matplotlib figures of run records, and the meshcat scene.

Heavy imports (matplotlib, meshcat) happen inside the submodules, never on
``import cooppin`` or ``import cooppin.viz``. The viewer's names are
importable from here (``from cooppin.viz import export_html``); each one
lives in the module named for its job:

- :mod:`~cooppin.viz.scene`: the 3-D scene of a run (:class:`RunScene`, :func:`build_scene`);
- :mod:`~cooppin.viz.overlays`: what shows at first, and the arrows' scale;
- :mod:`~cooppin.viz.export`: one self-contained HTML file, and its safety scan;
- :mod:`~cooppin.viz.server` and :mod:`~cooppin.viz.bridge`: the loopback meshcat server;
- :mod:`~cooppin.viz.live`: a run served to a browser tab, or streamed while it is simulated;
- :mod:`~cooppin.viz.page`, :mod:`~cooppin.viz.page_script`, :mod:`~cooppin.viz.panel`:
  the page's head-up display, controls, toggles and plot pane;
- :mod:`~cooppin.viz.meshes`: which meshes may be embedded, and COLLADA redraw;
- :mod:`~cooppin.viz.record_system`: the system of a run rebuilt from its record;
- :mod:`~cooppin.viz.figures`: matplotlib figures.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "DEFAULT_FPS": "scene", "PAYLOAD_RGB": "scene", "RunScene": "scene", "build_scene": "scene",
    "ArrowScale": "overlays", "Overlays": "overlays",
    "export_html": "export", "notebook_html": "export", "offline_visualizer": "export",
    "remote_references": "export", "static_html": "export",
    "LOOPBACK": "server", "MeshcatServer": "server", "check_port": "server",
    "LiveView": "live", "show_live": "live",
    "check_meshes": "meshes",
    "system_from_record": "record_system",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'cooppin.viz' has no attribute {name!r}")
    return getattr(importlib.import_module(f"cooppin.viz.{module}"), name)
