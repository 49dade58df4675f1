"""The run in a browser tab: a recorded run served until Ctrl-C, or a run streamed while it is simulated.

- :func:`show_live` starts a :class:`~cooppin.viz.server.MeshcatServer`
  (127.0.0.1 only), prints its URL and serves the run as an animation the page
  plays on open, at real time, looped (or paused at ``at_time``), with the
  same head-up display, controls, toggles and plots as an exported page,
  until Ctrl-C shuts the server down.
- :class:`LiveView` (``--meshcat --live``) serves the scene before the run
  starts, streams each logged sample to it while the simulation goes on
  (throttled to real time, and to :data:`~cooppin.viz.scene.DEFAULT_FPS`
  frames a second when the run is slower), then hands the tab the whole
  recording to scrub.

Streaming reads the samples the simulation logs. It uses the hook
``on_logged(t, rows)`` (called by ``Simulation.run`` after each flush of
logged samples, with their times and rows) when the simulation loop has it;
until then it sees the same rows where the loop's flush gets them (it wraps
the simulation object's ``_samples``, on that one object only). A sampled
run's rows also hold what its controller saw (``xom``, ``taucmd``, ...): the
streamed plots draw the commanded torques and the error it saw, dashed.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from cooppin.errors import CoopPinError, OptionError
from cooppin.record.record import Record
from cooppin.system.cooperative import CooperativeSystem
from cooppin.viz.frames import frames_from_arrays
from cooppin.viz.geometry import ROOT, Visualizer, send_panel, to_se3
from cooppin.viz.measured import measured_error
from cooppin.viz.overlays import ALL_OVERLAYS, ArrowScale, Overlays
from cooppin.viz.panel import hud_series, panel_meta, plot_series, send_scene_panel, title_of
from cooppin.viz.record_system import as_record
from cooppin.viz.scene import DEFAULT_FPS, RunScene
from cooppin.viz.server import MeshcatServer

#: Simulated time between two pieces of the streamed trace [s], and between plot updates.
_TRACE_PIECE = 0.2
_PLOT_EVERY = 0.25  # [s] wall time
#: Largest rate of plotted samples while streaming [Hz].
_PLOT_RATE = 50.0

#: A run function, as :func:`cooppin.runner.run_prepared`: ``(run, on_logged=..., **kwargs) -> (run, result, summary)``.
RunFunction = Callable[..., tuple[Any, Any, dict[str, Any]]]
#: One flush of logged samples: their times and rows {quantity: len(t) x width}.
_Logged = tuple[np.ndarray, dict[str, np.ndarray]]


def serve_recording(vis: Visualizer, scene: RunScene, title: str, at_time: float | None = None) -> None:
    """Hand a visualizer a recorded scene: the panel first, then the scene and its animation.

    Args:
        vis: The visualizer.
        scene: The recorded scene.
        title: The run's title.
        at_time: The run time the page opens paused at [s] (None: it plays).
    """
    send_scene_panel(vis, scene, title, at_time)
    scene.draw(vis)
    scene.apply(vis, 0 if at_time is None else scene.frame_at(at_time))
    # Last: a command after the animation would move nodes the page's clock has placed.
    vis.set_animation(scene.animation(vis), play=False, repetitions=1)


def _wait(server: MeshcatServer) -> None:
    while True:
        if server.process.poll() is not None:
            raise CoopPinError(f"the meshcat server exited (code {server.process.returncode})")
        time.sleep(0.25)


def show_live(source: Record | str | Path, system: CooperativeSystem | None = None,
              overlays: Overlays = ALL_OVERLAYS, fps: float = DEFAULT_FPS, open_browser: bool = False,
              port: int | None = None, stay: bool = True, out: TextIO | None = None,
              at_time: float | None = None, mesh_dirs: Sequence[str | Path] = ()) -> None:
    """Show a run in a browser tab: it plays at real time, looped, until Ctrl-C.

    Args:
        source: A run record or its folder (``--replay DIR``).
        system: The run's cooperative system (rebuilt from the record when omitted).
        overlays: Which overlays show at first.
        fps: Frames per second of the animation [Hz].
        open_browser: Also ask the desktop's browser to open the URL.
        port: Web port, 1-65535 (None: the first free one from 7000).
        stay: Keep serving until Ctrl-C (False: return once the scene is served).
        out: Where to print the URL and messages (default: stdout).
        at_time: Open paused at this run time [s] (None: play from the start).
        mesh_dirs: More folders meshes may come from.
    """
    out = sys.stdout if out is None else out
    record = as_record(source)
    scene = RunScene(record, system, overlays, fps, mesh_dirs)
    try:
        with MeshcatServer(port=port) as server:
            print(f"cooppin: meshcat viewer at {server.url} (Ctrl-C to quit)", file=out, flush=True)
            serve_recording(server.visualizer(), scene, title_of(record.summary), at_time)
            how = "opens paused at {at_time:g} s" if at_time is not None else "plays in a loop when the page opens"
            print(f"cooppin: the run ({scene.duration:g} s) {how.format(at_time=at_time)}; pause and scrub it with "
                  "the controls under the view", file=out, flush=True)
            if open_browser:
                import webbrowser

                webbrowser.open(server.url, new=2)
            if stay:
                _wait(server)
    except KeyboardInterrupt:
        print("cooppin: meshcat viewer stopped", file=out, flush=True)


class LiveScene(RunScene):
    """The scene of a run that has not happened yet, its frames streamed in later.

    It is drawn from the prepared run: the arms at their initial joint angles, the whole desired path.

    Args:
        run: The prepared run (:func:`cooppin.runner.prepare`).
        overlays: Which overlays show at first.
        fps: Frames per second of the animation [Hz].
        mesh_dirs: More folders meshes may come from.
    """

    def __init__(self, run: Any, overlays: Overlays = ALL_OVERLAYS, fps: float = DEFAULT_FPS,
                 mesh_dirs: Sequence[str | Path] = ()):
        s = run.system
        task = s.task
        x0 = task.to_vector(run.initial.pose0)
        zeros = np.zeros((1, s.m * s.n))
        frames = frames_from_arrays(s, [0.0], [x0], [x0], np.zeros((1, s.n)), [run.initial.q0_stacked],
                                    zeros, zeros, zeros)
        times = np.linspace(0.0, run.duration, 400)
        desired = np.array([to_se3(task.from_vector(run.trajectory.sample(t)[0]), frames.z_plane).translation
                            for t in times])
        self.record = None
        self.run_duration = float(run.duration)
        self._setup(s, overlays, fps, frames, desired, mesh_dirs)


class LiveView:
    """``--meshcat --live``: serve the scene, stream the run into it as it is simulated, keep the recording.

    Args:
        run: The prepared run (:func:`cooppin.runner.prepare`).
        overlays, fps, port, mesh_dirs: As for :func:`show_live`.
        realtime: Show a sample no earlier than its run time after the start (False: as soon as it is logged).
        out: Where to print the URL and messages (default: stdout).
        run_prepared: What :meth:`simulate` calls, ``run_prepared(run, on_logged=..., **kwargs)`` returning
            (run, result, summary): :func:`cooppin.runner.run_prepared`, which the caller passes
            (the viewer sits below the runner and does not import it).
    """

    def __init__(self, run: Any, overlays: Overlays = ALL_OVERLAYS, fps: float = DEFAULT_FPS,
                 port: int | None = None, mesh_dirs: Sequence[str | Path] = (), realtime: bool = True,
                 out: TextIO | None = None, run_prepared: RunFunction | None = None):
        self.run, self.fps, self.realtime = run, float(fps), realtime
        self.run_prepared = run_prepared
        #: A sampled controller's run: the plots also show what it saw and commanded.
        self.measured = bool(run.digital.sampled)
        self.overlays, self.mesh_dirs = overlays, mesh_dirs
        self.out = sys.stdout if out is None else out
        self.scene = LiveScene(run, overlays, fps, mesh_dirs)
        sc = run.scenario
        self.title = " · ".join(str(p) for p in (sc.name, f"case {sc.case}" if sc.case else None,
                                                 run.controller.name) if p)
        self.server = MeshcatServer(port=port)
        self.vis = self.server.visualizer()
        print(f"cooppin: meshcat viewer at {self.server.url} (Ctrl-C to quit); the run streams there as it is "
              "simulated", file=self.out, flush=True)
        send_panel(self.vis, "meta", panel_meta(self.scene, self.title, duration=run.duration, live=True,
                                                measured=self.measured))
        self.scene.draw(self.vis)
        self._queue: queue.Queue[_Logged | None] = queue.Queue()
        self._thread = threading.Thread(target=self._stream, name="cooppin-live", daemon=True)
        self.shown: list[tuple[float, float]] = []  # (run time, wall time) of each frame streamed
        self.error: BaseException | None = None

    def on_logged(self, t: np.ndarray, rows: dict[str, np.ndarray]) -> None:
        """The simulation logged these samples (times t, rows {quantity: len(t) x width})."""
        self._queue.put((np.array(t, dtype=float), {k: np.array(v, dtype=float) for k, v in rows.items()}))

    def simulate(self, **kwargs: Any) -> tuple[Any, Any, dict[str, Any]]:
        """Run the simulation (here, in this thread) while the stream shows it: ``run_prepared(run, **kwargs)``.

        Args:
            **kwargs: Passed on to the run function (``out``, ``progress``, ``overwrite``).

        Raises:
            OptionError: If the view was made without a ``run_prepared`` function.
        """
        if self.run_prepared is None:
            raise OptionError("LiveView.simulate needs the run function: LiveView(run, ..., "
                              "run_prepared=cooppin.runner.run_prepared)")
        self._thread.start()
        try:
            return self.run_prepared(self.run, on_logged=self.on_logged, **kwargs)
        finally:
            self._queue.put(None)

    # ---------------------------------------------------------- streaming
    def _stream(self) -> None:
        try:
            self._stream_samples()
        except BaseException as exc:  # reported by finish(); the run itself goes on
            self.error = exc

    def _stream_samples(self) -> None:
        s, scene, vis = self.run.system, self.scene, self.vis
        z = scene.frames.z_plane
        t_all: list[np.ndarray] = []
        rows_all: dict[str, list[np.ndarray]] = {}
        count, shown, done = 0, -1, False
        start = None
        trace_from, trace_points, pieces = 0.0, [], 0
        plotted, last_plot = 0, 0.0
        hud: list[dict[str, list[float | None]]] = []
        period = 1.0 / self.fps
        while True:
            items, ended = self._take(period)
            done = done or ended
            for times, logged in items:
                t_all.append(times)
                for key, value in logged.items():
                    rows_all.setdefault(key, []).append(value)
                count += times.size
            if count == 0:
                if done:
                    return
                continue
            t = np.concatenate(t_all) if len(t_all) > 1 else t_all[0]
            t_all = [t]
            rows = {k: (np.concatenate(v) if len(v) > 1 else v[0]) for k, v in rows_all.items()}
            rows_all = {k: [v] for k, v in rows.items()}
            now = time.monotonic()
            if start is None:
                start = now - float(t[0])
            target = t[-1] if not self.realtime else min(t[-1], now - start)
            k = int(np.searchsorted(t, target + 1e-12, side="right") - 1)
            if k > shown and (shown < 0 or t[k] - t[shown] >= period * 0.999 or k == count - 1):
                f = frames_from_arrays(s, t[k:k + 1], rows["xo"][k:k + 1], rows["xd"][k:k + 1], rows["e"][k:k + 1],
                                       rows["q"][k:k + 1], rows["Fe"][k:k + 1], rows["FI"][k:k + 1],
                                       rows["FId"][k:k + 1], z_plane=z)
                previous = None if shown < 0 else {"Fe": self._forces(rows["Fe"][shown]),
                                                   "FI": self._forces(rows["FI"][shown])}
                scene.apply_state(vis, f.q[0], f.payload[0], f.desired[0], f.grippers[0],
                                  {"Fe": f.Fe[0], "FI": f.FI[0]}, previous)
                trace_points.append(f.payload[0].translation)
                if t[k] - trace_from >= _TRACE_PIECE or (done and k == count - 1):
                    if len(trace_points) > 1:
                        scene.draw_trace_segment(vis[ROOT], pieces, np.array(trace_points))
                        pieces += 1
                    trace_points, trace_from = trace_points[-1:], float(t[k])
                hud.append(hud_series(f))
                send_panel(vis, "now", {"t": float(t[k])})
                shown = k
                self.shown.append((float(t[k]), now))
            if now - last_plot >= _PLOT_EVERY or (done and shown == count - 1):
                last_plot = now
                self._send_plots(t, rows, plotted, shown, hud)
                plotted, hud = shown + 1, []
                self._rescale(rows)
            if done and shown == count - 1:
                return

    def _take(self, timeout: float) -> tuple[list[_Logged], bool]:
        """The samples logged since the last call (waiting ``timeout`` s for the first), and whether the run ended."""
        items: list[_Logged] = []
        done = False
        try:
            item = self._queue.get(timeout=timeout)
            while True:
                if item is None:
                    done = True
                else:
                    items.append(item)
                item = self._queue.get_nowait()
        except queue.Empty:
            pass
        return items, done

    def _forces(self, wrenches: np.ndarray) -> np.ndarray:
        s = self.run.system
        forces: np.ndarray = s.task.force_vector(np.asarray(wrenches).reshape(s.m, s.n))
        return forces

    def _send_plots(self, t: np.ndarray, rows: dict[str, np.ndarray], start: int, end: int,
                    hud: list[dict[str, list[float | None]]]) -> None:
        """Send the samples start..end (at most :data:`_PLOT_RATE` a second) and the frames shown since."""
        if end < start:
            return
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        stride = max(1, int(round(1.0 / (_PLOT_RATE * dt)))) if dt > 0 else 1
        keep = np.arange(start, end + 1)
        keep = keep[keep % stride == 0]
        data = {}
        if keep.size:
            s = self.run.system
            seen = {}
            if self.measured and "taucmd" in rows and "xom" in rows:  # the sampled loop logs what it saw
                seen = {"taucmd": rows["taucmd"][keep],
                        "em": measured_error(s.task, rows["xd"][keep], rows["xom"][keep])}
            data["plots"] = plot_series(s, t[keep], rows["e"][keep], rows["tau"][keep], rows["FI"][keep],
                                        rows["FId"][keep], limit=keep.size, **seen)
        if hud:
            data["hud"] = {key: sum((h[key] for h in hud), []) for key in hud[0]}
        if data:
            send_panel(self.vis, "append", data)

    def _rescale(self, rows: dict[str, np.ndarray]) -> None:
        """The arrows' scale from the samples so far (a percentile, as for a recording); the legend follows."""
        changed = False
        for kind in ("Fe", "FI"):
            given = self.overlays.force_scale if kind == "Fe" else self.overlays.internal_force_scale
            scale = ArrowScale.of(self._forces_all(rows[kind]), self.scene.size, given)
            if abs(scale.metres_per_newton - self.scene.scales[kind].metres_per_newton) > 1e-12:
                self.scene.scales[kind] = scale
                changed = True
        if changed:
            send_panel(self.vis, "meta", panel_meta(self.scene, self.title, duration=self.run.duration, live=True,
                                                    measured=self.measured))

    def _forces_all(self, wrenches: np.ndarray) -> np.ndarray:
        s = self.run.system
        forces: np.ndarray = s.task.force_vector(np.asarray(wrenches).reshape(-1, s.m, s.n))
        return forces

    # ------------------------------------------------------------- after
    def finish(self, record_dir: Record | str | Path, at_time: float | None = None, stay: bool = True,
               interrupted: bool = False) -> None:
        """Let the stream catch up, hand the tab the recording, and serve it until Ctrl-C.

        Args:
            record_dir: The run's record or its folder.
            at_time: The run time the page opens paused at [s] (None: it plays).
            stay: Serve until Ctrl-C (False: return once the recording is handed over).
            interrupted: The run was stopped with Ctrl-C; close at once (the record keeps the samples).
        """
        try:
            if interrupted:
                return
            while self._thread.is_alive():
                self._thread.join(timeout=0.25)
            if self.error is not None:
                print(f"cooppin: the live stream stopped: {self.error}", file=sys.stderr, flush=True)
            record = as_record(record_dir)
            scene = RunScene(record, self.run.system, self.overlays, self.fps, self.mesh_dirs)
            serve_recording(self.vis, scene, self.title, at_time)
            print(f"cooppin: the run ({scene.duration:g} s) is recorded; scrub or replay it in the tab",
                  file=self.out, flush=True)
            if stay:
                _wait(self.server)
        except KeyboardInterrupt:
            print("cooppin: meshcat viewer stopped", file=self.out, flush=True)
        finally:
            self.close()

    def close(self) -> None:
        """Stop the streaming (no more samples come) and the meshcat server."""
        self._queue.put(None)
        self.server.close()
