"""The viewer's page: meshcat's 3-D view with a head-up display, controls, toggles and a plot pane.

One page serves both ways of looking at a run:

- exported (:func:`static_page`): meshcat's viewer script inline and every
  command embedded (the panel's first, then the scene's, in tree order), so
  the file opens from disk with no server and loads nothing;
- live (:func:`live_page`): served by cooppin's loopback server
  (:mod:`cooppin.viz.bridge`), which sends the same commands over its websocket.

Layout: the 3-D view on the left with the head-up display (top left), the
toggles under it, the controls along its bottom edge and meshcat's own
controls (top right); the plot pane on the right (closable). The script is
:data:`cooppin.viz.page_script.PAGE_JS`.
"""

from __future__ import annotations

import html

from cooppin.viz.page_script import PAGE_JS

PAGE_CSS = """
html, body { margin: 0; height: 100%; overflow: hidden; font: 13px/1.35 system-ui, -apple-system, "Segoe UI",
  sans-serif; color: #1d1f23; background: #f3f3f5; }
#cooppin-view { position: absolute; left: 0; top: 0; bottom: 0; right: var(--plots-w); }
body.plots-closed #cooppin-view { right: 0; }
body { --plots-w: clamp(300px, 34vw, 560px); }
#meshcat-pane { width: 100%; height: 100vh; overflow: hidden; }
.cooppin-box { position: absolute; background: rgba(255, 255, 255, 0.88); border: 1px solid #d4d5da;
  border-radius: 6px; box-shadow: 0 1px 4px rgba(0, 0, 0, 0.08); padding: 6px 9px; z-index: 5; }
#cooppin-hud { left: 10px; top: 10px; min-width: 230px; font-variant-numeric: tabular-nums; }
#cooppin-title { font-weight: 600; margin-bottom: 3px; }
#cooppin-hud .row b { font-weight: 600; }
#cooppin-hud .sub { color: #555; font-size: 12px; }
#cooppin-legend { margin-top: 5px; border-top: 1px solid #e2e2e6; padding-top: 4px; font-size: 12px; }
#cooppin-legend .note, #cooppin-status { color: #666; font-size: 11px; }
.swatch { display: inline-block; width: 14px; height: 4px; border-radius: 2px; margin: 0 6px 3px 0;
  vertical-align: middle; }
#cooppin-side { left: 10px; bottom: 58px; font-size: 12px; max-height: 45vh; overflow-y: auto; }
#cooppin-side label { display: block; white-space: nowrap; cursor: pointer; }
#cooppin-side input { margin: 0 5px 0 0; vertical-align: -2px; }
#cooppin-side .head { font-weight: 600; margin-bottom: 2px; }
#cooppin-bar { left: 10px; right: 10px; bottom: 10px; display: flex; align-items: center; gap: 9px;
  padding: 5px 9px; }
#cooppin-bar button { font-size: 14px; min-width: 38px; height: 28px; border: 1px solid #b9bbc2; border-radius: 4px;
  background: #fff; cursor: pointer; }
#cooppin-scrub { flex: 1; min-width: 80px; }
#cooppin-clock { font-variant-numeric: tabular-nums; white-space: nowrap; min-width: 110px; text-align: right; }
#cooppin-plots { position: absolute; right: 0; top: 0; bottom: 0; width: var(--plots-w); background: #fff;
  border-left: 1px solid #d4d5da; overflow-y: auto; }
body.plots-closed #cooppin-plots { display: none; }
#cooppin-plots-inner { position: relative; padding: 6px 8px 10px 8px; }
#cooppin-plots h2 { font-size: 13px; margin: 2px 0 4px 0; }
#cooppin-plots-note { color: #555; font-size: 11px; margin: -2px 0 5px 0; }
.plot { margin-bottom: 6px; }
.plot-head { font-size: 11px; cursor: pointer; user-select: none; white-space: nowrap; overflow: hidden; }
.plot-title { font-weight: 600; margin-right: 6px; }
.plot-range { color: #888; margin-right: 6px; }
.plot-key { margin-right: 5px; }
.plot canvas { display: block; cursor: crosshair; }
#cooppin-cursor { position: absolute; top: 0; width: 0; border-left: 1.5px solid rgba(200, 30, 30, 0.85);
  pointer-events: none; z-index: 3; }
.dg.ac { z-index: 6 !important; }
"""

PANEL_HTML = """
<div id="cooppin-view">
  <div id="meshcat-pane"></div>
  <div id="cooppin-hud" class="cooppin-box" aria-live="polite">
    <div id="cooppin-title">cooppin</div>
    <div class="row">t = <b id="hud-t">–</b> s</div>
    <div class="row">|e<sub>o</sub>| = <b id="hud-e">–</b></div>
    <div class="sub"><span id="cooppin-ep-label">position, angle</span>: <span id="hud-ep">–</span></div>
    <div class="row">max<sub>i</sub> |F<sub>I,i</sub> − F<sub>Id,i</sub>| = <b id="hud-fi">–</b> N</div>
    <div id="cooppin-legend"></div>
    <div id="cooppin-status"></div>
  </div>
  <div id="cooppin-side" class="cooppin-box">
    <div class="head">Show</div>
    <div id="cooppin-toggles"></div>
    <label><input type="checkbox" id="cooppin-hud-on" checked>head-up display</label>
    <label><input type="checkbox" id="cooppin-plots-on" checked>plots</label>
  </div>
  <div id="cooppin-bar" class="cooppin-box">
    <button id="cooppin-play" title="play / pause (space)">▶</button>
    <input id="cooppin-scrub" type="range" min="0" max="1" step="0.001" value="0" title="run time">
    <span id="cooppin-clock">0.00 / 0.00 s</span>
    <select id="cooppin-speed" title="playback speed">
      <option value="0.1">0.1×</option><option value="0.25">0.25×</option><option value="0.5">0.5×</option>
      <option value="1" selected>1×</option><option value="2">2×</option><option value="4">4×</option>
    </select>
    <label title="start again at the end"><input type="checkbox" id="cooppin-loop" checked> loop</label>
    <button id="cooppin-reframe" title="frame the camera on the scene">frame</button>
  </div>
</div>
<div id="cooppin-plots"><div id="cooppin-plots-inner"><h2>Time series</h2>
<div id="cooppin-plots-note" hidden></div><div id="cooppin-cursor"></div></div></div>
"""

_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>{css}</style>
</head>
<body>
{panel}
{viewer_script}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
</script>
<script>{page_js}</script>
<script>
{boot}
</script>
</body>
</html>
"""

_STATIC_BOOT = """(function () {{
    cooppin.start();
    var commands = [
{commands}
    ];
    for (var i = 0; i < commands.length; i++) {{
        var text = atob(commands[i]);
        var bytes = new Uint8Array(text.length);
        for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
        viewer.handle_command_bytearray(bytes);
    }}
}})();"""

_LIVE_BOOT = """cooppin.start();
try {
    viewer.connect();
} catch (e) {
    console.info("Not connected to the cooppin meshcat server: ", e);
}"""


def static_page(title: str, viewer_js: str, commands: list[str]) -> str:
    """The exported page: meshcat's viewer script inline, and the commands (base64 msgpack) embedded.

    Args:
        title: The page's title.
        viewer_js: meshcat's viewer script (its ``main.min.js``).
        commands: The commands, base64-encoded msgpack.
    """
    return _PAGE.format(title=html.escape(title), css=PAGE_CSS, panel=PANEL_HTML,
                        viewer_script=f"<script>\n{viewer_js}\n</script>", page_js=PAGE_JS,
                        boot=_STATIC_BOOT.format(commands=",\n".join(f'"{c}"' for c in commands)))


def live_page(title: str = "cooppin (live)") -> str:
    """The live page the loopback server serves; the viewer script is the server's own ``main.min.js``.

    Args:
        title: The page's title.
    """
    return _PAGE.format(title=html.escape(title), css=PAGE_CSS, panel=PANEL_HTML,
                        viewer_script='<script src="main.min.js"></script>', page_js=PAGE_JS, boot=_LIVE_BOOT)
