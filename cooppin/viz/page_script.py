"""The page's own script: its clock and controls, the head-up display, the toggles and the plot pane.

It runs after meshcat's viewer is built (``viewer``) and before any command
reaches it, and exposes ``window.cooppin`` (tests read ``cooppin.time``,
``cooppin.playing`` and call ``cooppin.seek(t)``). What it does:

- takes the ``cooppin_panel`` commands (:class:`~cooppin.viz.geometry.PanelCommand`)
  out of meshcat's command stream;
- drives meshcat's animation with its own clock: plays on open at real time,
  looped, unless the page was asked to open paused at a time (``--at``); the
  play/pause button, the time slider, the speed menu, the loop box, the space
  bar and the arrow keys control it, and meshcat's own Animations controls
  (play, pause, reset, time) are routed to it;
- while a run streams (no animation yet) shows the time the stream shows;
- frames the camera on the scene's bounding box for the pane's real shape;
- writes the head-up display (HTML: time, error norm, largest |F_I - F_Id|, the
  arrows' scales) at the animation frame shown;
- switches the overlays and each arm (meshcat's scene tree switches them too);
- draws the plots on canvases, with a cursor at the time shown; a click on a
  plot moves the clock there, a click on its title switches its y range
  between "past the start-up" and "whole run"; for a sampled controller's run
  (``meta.measured``) the pane's note says what the dashed lines of the error
  and torque plots are (what the controller saw, what it commanded).
"""

PAGE_JS = r"""
(function () {
"use strict";
var viewer = window.viewer, an = viewer.animator;
var P = window.cooppin = {meta: null, series: null, time: 0, playing: false, speed: 1, loop: true,
  attached: false, duration: 0, liveTime: null, streamed: false, plotsDirty: true, plotRedrawn: 0};
function $(id) { return document.getElementById(id); }
function clamp(x, lo, hi) { return Math.max(lo, Math.min(hi, x)); }
function fmt(x, digits) { return (x === null || x === undefined || !isFinite(x)) ? "–" : x.toFixed(digits); }
function sci(x) {
  if (x === null || x === undefined || !isFinite(x)) return "–";
  var a = Math.abs(x);
  if (a === 0) return "0";
  return (a !== 0 && (a < 1e-3 || a >= 1e4)) ? x.toExponential(2) : x.toPrecision(3);
}
function nearest(ts, t) {  // index of the last sample at or before t (first if none)
  var lo = 0, hi = ts.length - 1;
  if (hi < 0) return -1;
  if (t <= ts[0]) return 0;
  while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid - 1; }
  return lo;
}

// ------------------------------------------------------------ commands
var handle = viewer.handle_command.bind(viewer);
viewer.handle_command = function (cmd) {
  if (cmd && cmd.type === "cooppin_panel") { receive(cmd.op, cmd.data); viewer.set_dirty(); return; }
  handle(cmd);
};
function receive(op, data) {
  if (op === "meta") { P.meta = data; setup(); }
  else if (op === "series") { P.series = data; P.plotsDirty = true; }
  else if (op === "append") { append(data); }
  else if (op === "now") { P.liveTime = data.t; P.streamed = true; }
}
function append(data) {
  if (!P.series) { P.series = data; P.plotsDirty = true; return; }
  function extend(into, more) {
    for (var k in more) {
      if (Array.isArray(more[k]) && (more[k].length === 0 || !Array.isArray(more[k][0]))) {
        into[k] = (into[k] || []).concat(more[k]);
      } else if (Array.isArray(more[k])) {
        into[k] = into[k] || [];
        for (var i = 0; i < more[k].length; i++) { into[k][i] = into[k][i] || []; extend(into[k][i], more[k][i]); }
      } else if (typeof more[k] === "object" && more[k] !== null) { into[k] = into[k] || {}; extend(into[k], more[k]); }
    }
  }
  extend(P.series, data);
  P.plotsDirty = true;
}

// ---------------------------------------------------------- the clock
var load = an.load.bind(an);
an.load = function (animations, options) { options = options || {}; options.play = false; load(animations, options);
  attach(); };
an.play = function () { play(); };
an.pause = function () { pause(); };
an.seek = function (t) { seek(t); };
function attach() {
  P.attached = an.actions.length > 0;
  if (!P.attached) return;
  an.actions.forEach(function (a) { a.play(); });
  P.duration = P.meta ? P.meta.duration : an.duration;
  var start = (P.meta && P.meta.start) || {time: 0, paused: false};
  if (P.streamed) start = {time: P.duration, paused: true};  // this tab watched the run: stay at its end
  $("cooppin-scrub").max = P.duration;
  seek(start.time);
  if (start.paused) pause(); else play();
  status();
}
function seek(t) {
  t = clamp(+t || 0, 0, P.duration);
  P.time = t;
  if (P.attached) {
    an.actions.forEach(function (a) { a.enabled = true; a.paused = false; a.time = Math.min(t, a._clip.duration); });
    an.mixer.update(0);
    an.display_progress(t);
  }
  viewer.set_dirty();
  show();
}
function play() {
  if (!P.attached) return;
  if (P.time >= P.duration - 1e-9) seek(0);
  P.playing = true; P.last = performance.now(); button();
}
function pause() { P.playing = false; button(); }
function button() { var b = $("cooppin-play"); if (b) b.textContent = P.playing ? "❚❚" : "▶"; }
function tick(now) {
  requestAnimationFrame(tick);
  if (P.playing && P.attached) {
    var dt = Math.min((now - P.last) / 1000, 0.25);
    P.last = now;
    var t = P.time + dt * P.speed;
    if (t > P.duration) {
      if (P.loop && P.duration > 0) t = t % P.duration; else { t = P.duration; pause(); }
    }
    seek(t);
  } else if (!P.attached && P.liveTime !== null && P.meta) {
    P.time = P.liveTime - P.meta.t0; show();
  }
  if (P.plotsDirty && now - P.plotRedrawn > 250) { P.plotRedrawn = now; drawPlots(); show(); }
}

// --------------------------------------------------------------- setup
function setup() {
  var m = P.meta;
  document.title = m.title + " – cooppin";
  $("cooppin-title").textContent = m.title;
  P.duration = P.attached ? P.duration : m.duration;
  $("cooppin-scrub").max = m.duration;
  var first = !P.setUp;
  P.setUp = true;
  if (first) { $("cooppin-hud").style.display = m.hud ? "" : "none"; $("cooppin-hud-on").checked = m.hud; }
  var legend = $("cooppin-legend"); legend.innerHTML = "";
  ["Fe", "FI"].forEach(function (k) {
    var a = m.arrows[k], row = document.createElement("div");
    row.innerHTML = '<span class="swatch"></span><b></b> <span></span>';
    row.children[0].style.background = a.colour; row.children[1].textContent = a.label;
    row.children[2].textContent = a.legend;
    legend.appendChild(row);
  });
  var note = document.createElement("div"); note.className = "note";
  note.textContent = "a cut arrow carries a dark band"; legend.appendChild(note);
  $("cooppin-ep-label").textContent = m.planar ? "position, angle" : "position, orientation";
  var box = $("cooppin-toggles"), kept = {};  // a new description (while a run streams) keeps the user's choices
  box.querySelectorAll("input").forEach(function (i) { kept[i.dataset.key] = i.checked; });
  box.innerHTML = "";
  m.toggles.forEach(function (tg) {
    var label = document.createElement("label"), input = document.createElement("input");
    input.type = "checkbox"; input.checked = (tg.key in kept) ? kept[tg.key] : tg.on; input.dataset.key = tg.key;
    input.addEventListener("change", function () { toggle(tg, input.checked); });
    var sw = document.createElement("span"); sw.className = "swatch"; sw.style.background = tg.colour;
    label.appendChild(input); label.appendChild(sw); label.appendChild(document.createTextNode(tg.label));
    box.appendChild(label);
    tg.input = input;
    toggle(tg, input.checked);
  });
  var seen = $("cooppin-plots-note");
  seen.hidden = !m.measured;
  seen.textContent = m.measured ? "dashed: as the controller saw/commanded it: the error it saw, x_od − x_om, "
    + "and its torque command before delay and limits (in the F_I plots, dashed is F_Id)" : "";
  if (first) { plotsOpen(m.plots_open); frameCamera(); }
  P.plotBoxes = null; P.plotsDirty = true;
  status();
  show();
}
function toggle(tg, on) {
  tg.paths.forEach(function (p) { viewer.scene_tree.find(p).set_property("visible", on); });
  viewer.set_dirty();
}
function plotsOpen(open) {
  document.body.classList.toggle("plots-closed", !open);
  $("cooppin-plots-on").checked = open;
  viewer.set_3d_pane_size();
  P.plotsDirty = true;
}
function status() {
  var m = P.meta; if (!m) return;
  var text = P.attached ? ("recorded run, " + fmt(P.duration, 2) + " s" + (P.loop ? ", looped" : ""))
    : (m.live ? "live: the run is being simulated" : "waiting for the run");
  $("cooppin-status").textContent = text;
}
function frameCamera() {
  var c = P.meta && P.meta.camera; if (!c) return;
  var pane = $("meshcat-pane"), aspect = Math.max(pane.offsetWidth, 1) / Math.max(pane.offsetHeight, 1);
  var tv = Math.tan(c.fov * Math.PI / 360), th = tv * aspect, d = c.direction;
  var f = [-d[0], -d[1], -d[2]], r = [f[1], -f[0], 0], rn = Math.hypot(r[0], r[1]) || 1;
  r = [r[0] / rn, r[1] / rn, 0];
  var u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
  var D = 0, h = c.half;
  [-1, 1].forEach(function (sx) { [-1, 1].forEach(function (sy) { [-1, 1].forEach(function (sz) {
    var p = [sx * h[0], sy * h[1], sz * h[2]];
    var along = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
    var x = Math.abs(p[0] * r[0] + p[1] * r[1] + p[2] * r[2]), y = Math.abs(p[0] * u[0] + p[1] * u[1] + p[2] * u[2]);
    D = Math.max(D, along + Math.max(x / th, y / tv));
  }); }); });
  D *= 1.1;
  viewer.camera.position.set(d[0] * D, d[2] * D, -d[1] * D);
  viewer.controls.target.set(0, 0, 0);
  viewer.controls.update();
  viewer.set_dirty();
}

// ------------------------------------------------------ what is shown
function show() {
  var m = P.meta; if (!m) return;
  var t = m.t0 + P.time;
  $("cooppin-clock").textContent = fmt(P.time, 2) + " / " + fmt(P.duration, 2) + " s";
  var scrub = $("cooppin-scrub"); if (!P.dragging) scrub.value = P.time;
  $("hud-t").textContent = fmt(t, 3);
  var s = P.series && P.series.hud;
  if (s && s.t && s.t.length) {
    var k = nearest(s.t, t);
    $("hud-e").textContent = sci(s.e[k]);
    $("hud-ep").textContent = sci(s.ep[k]) + " m, " + sci(s.ea[k]) + " rad";
    $("hud-fi").textContent = sci(s.fi[k]);
    $("cooppin-hud").dataset.frame = k;
  }
  if (m.toggles) m.toggles.forEach(function (tg) {
    if (tg.input) tg.input.checked = viewer.scene_tree.find(tg.paths[0]).object.visible;
  });
  cursor(t);
}

// ---------------------------------------------------------------- plots
var PAD = {l: 50, r: 10, t: 4, b: 16}, PLOT_H = 112;
function value(series, key) { var v = series; for (var i = 0; i < key.length; i++) { v = v && v[key[i]]; } return v; }
function niceStep(span, count) {
  var raw = span / Math.max(count, 1), p = Math.pow(10, Math.floor(Math.log10(raw))), m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}
function tickText(v, step) {
  var a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(0);
  var digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  return v.toFixed(Math.min(digits, 6));
}
function buildPlots() {
  var inner = $("cooppin-plots-inner"); inner.querySelectorAll(".plot").forEach(function (e) { e.remove(); });
  P.plotBoxes = P.meta.plots.map(function (def, j) {
    var box = document.createElement("div"); box.className = "plot";
    var head = document.createElement("div"); head.className = "plot-head";
    var title = document.createElement("span"); title.className = "plot-title";
    title.textContent = def.title + " [" + def.unit + "]";
    head.appendChild(title);
    var range = document.createElement("span"); range.className = "plot-range"; head.appendChild(range);
    def.lines.forEach(function (ln) {
      if (ln.dashed) return;
      var key = document.createElement("span"); key.className = "plot-key"; key.style.color = ln.colour;
      key.textContent = ln.label; head.appendChild(key);
    });
    var canvas = document.createElement("canvas");
    box.appendChild(head); box.appendChild(canvas); inner.appendChild(box);
    var pb = {def: def, canvas: canvas, range: range, full: !!def.log};
    head.addEventListener("click", function () { pb.full = !pb.full; P.plotsDirty = true; });
    canvas.addEventListener("click", function (ev) {
      var rect = canvas.getBoundingClientRect(), w = rect.width - PAD.l - PAD.r;
      seek(clamp((ev.clientX - rect.left - PAD.l) / w, 0, 1) * P.duration);
    });
    return pb;
  });
}
function drawPlots() {
  P.plotsDirty = false;
  if (!P.meta || document.body.classList.contains("plots-closed")) return;
  if (!P.plotBoxes) buildPlots();
  var s = P.series && P.series.plots, m = P.meta, dpr = window.devicePixelRatio || 1;
  P.plotBoxes.forEach(function (pb) {
    var c = pb.canvas, W = c.parentElement.clientWidth, H = PLOT_H;
    c.style.width = W + "px"; c.style.height = H + "px"; c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
    var g = c.getContext("2d"); g.setTransform(dpr, 0, 0, dpr, 0, 0); g.clearRect(0, 0, W, H);
    var x0 = PAD.l, x1 = W - PAD.r, y0 = PAD.t, y1 = H - PAD.b;
    var T0 = m.t0, T1 = m.t0 + Math.max(m.duration, 1e-9);
    function X(t) { return x0 + (t - T0) / (T1 - T0) * (x1 - x0); }
    var ts = s ? s.t : [], lo = Infinity, hi = -Infinity, from = pb.full ? -Infinity : T0 + m.zoom_from;
    var lines = pb.def.lines.map(function (ln) { return {ln: ln, v: s ? value(s, ln.key) || [] : []}; });
    var log = pb.def.log;
    lines.forEach(function (L) {
      for (var i = 0; i < L.v.length; i++) {
        var y = L.v[i]; if (y === null || !isFinite(y) || ts[i] < from) continue;
        if (log) { if (y <= 0) continue; y = Math.log10(y); }
        lo = Math.min(lo, y); hi = Math.max(hi, y);
      }
    });
    if (!isFinite(lo)) { lo = log ? -6 : -1; hi = log ? 0 : 1; }
    if (hi - lo < 1e-12) { var mid = lo; lo = mid - (log ? 1 : Math.max(Math.abs(mid) * 0.1, 1e-9));
      hi = mid + (log ? 1 : Math.max(Math.abs(mid) * 0.1, 1e-9)); }
    var pad = 0.08 * (hi - lo); lo -= pad; hi += pad;
    if (log) { lo = Math.floor(lo); hi = Math.ceil(hi); }
    function Y(y) { return y1 - (y - lo) / (hi - lo) * (y1 - y0); }
    pb.range.textContent = log ? "" : (pb.full ? "whole run" : "y past t = " + fmt(m.zoom_from, 2) + " s");
    g.font = "10px sans-serif"; g.fillStyle = "#555"; g.strokeStyle = "#e3e3e6"; g.lineWidth = 1;
    var step = log ? Math.max(1, Math.ceil((hi - lo) / 4)) : niceStep(hi - lo, 4);
    g.textAlign = "right"; g.textBaseline = "middle";
    for (var kv = Math.ceil(lo / step); kv * step <= hi + 1e-12; kv++) {
      var v = kv * step;
      g.beginPath(); g.moveTo(x0, Y(v) + 0.5); g.lineTo(x1, Y(v) + 0.5); g.stroke();
      g.fillText(log ? "1e" + Math.round(v) : tickText(v, step), x0 - 4, Y(v));
    }
    var tstep = niceStep(T1 - T0, 5); g.textAlign = "center"; g.textBaseline = "top";
    for (var kt = Math.ceil(T0 / tstep - 1e-9); kt * tstep <= T1 + 1e-9; kt++) {
      var tt = kt * tstep;
      g.beginPath(); g.moveTo(X(tt) + 0.5, y0); g.lineTo(X(tt) + 0.5, y1); g.stroke();
      g.fillText(tickText(tt, tstep), X(tt), y1 + 2);
    }
    g.strokeStyle = "#999"; g.strokeRect(x0 + 0.5, y0 + 0.5, x1 - x0, y1 - y0);
    g.save(); g.beginPath(); g.rect(x0, y0, x1 - x0, y1 - y0); g.clip();
    lines.forEach(function (L) {
      g.strokeStyle = L.ln.colour; g.lineWidth = 1.3; g.setLineDash(L.ln.dashed ? [4, 3] : []);
      g.beginPath(); var down = false;
      for (var i = 0; i < L.v.length; i++) {
        var y = L.v[i];
        if (y === null || !isFinite(y) || (log && y <= 0)) { down = false; continue; }
        var py = Y(log ? Math.log10(y) : y), px = X(ts[i]);
        if (down) g.lineTo(px, py); else { g.moveTo(px, py); down = true; }
      }
      g.stroke();
    });
    g.restore();
  });
}
function cursor(t) {
  var line = $("cooppin-cursor"), m = P.meta;
  if (!m || !P.plotBoxes || !P.plotBoxes.length) { line.style.display = "none"; return; }
  var first = P.plotBoxes[0].canvas, inner = $("cooppin-plots-inner");
  var W = first.clientWidth, frac = clamp((t - m.t0) / Math.max(m.duration, 1e-9), 0, 1);
  var left = first.offsetLeft + PAD.l + frac * (W - PAD.l - PAD.r);
  line.style.display = ""; line.style.left = left.toFixed(1) + "px"; line.style.height = inner.scrollHeight + "px";
  line.dataset.t = t.toFixed(4);
}

// ------------------------------------------------------------ controls
P.start = function () {
  $("cooppin-play").addEventListener("click", function () { if (P.playing) pause(); else play(); });
  var scrub = $("cooppin-scrub");
  scrub.addEventListener("input", function () { P.dragging = true; seek(+scrub.value); });
  scrub.addEventListener("change", function () { P.dragging = false; });
  $("cooppin-speed").addEventListener("change", function () { P.speed = +this.value; });
  $("cooppin-loop").addEventListener("change", function () { P.loop = this.checked; status(); });
  $("cooppin-reframe").addEventListener("click", frameCamera);
  $("cooppin-hud-on").addEventListener("change", function () {
    $("cooppin-hud").style.display = this.checked ? "" : "none"; });
  $("cooppin-plots-on").addEventListener("change", function () { plotsOpen(this.checked); });
  window.addEventListener("resize", function () { P.plotsDirty = true; });
  document.addEventListener("keydown", function (ev) {
    if (ev.target && (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT")) return;
    var step = 1 / ((P.meta && P.meta.fps) || 30);
    if (ev.key === " ") { ev.preventDefault(); if (P.playing) pause(); else play(); }
    else if (ev.key === "ArrowRight") { pause(); seek(P.time + step); }
    else if (ev.key === "ArrowLeft") { pause(); seek(P.time - step); }
  });
  requestAnimationFrame(tick);
};
P.play = play; P.pause = pause; P.seek = seek; P.frameCamera = frameCamera;
})();
"""
