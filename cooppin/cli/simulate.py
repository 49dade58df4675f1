"""``cooppin simulate`` and ``cooppin describe``: one run, and what cooppin reads from a URDF."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from typing import TYPE_CHECKING, Any

from cooppin.cli import ArgumentParser, add_scenario_arguments, float_list, one_line, positive_float
from cooppin.errors import OptionError

if TYPE_CHECKING:  # the run's and the viewer's modules load when the command runs
    from cooppin.runner import RunOptions
    from cooppin.system.cooperative import CooperativeSystem
    from cooppin.viz.live import LiveView
    from cooppin.viz.overlays import Overlays


def describe_command(args: argparse.Namespace) -> int:
    """Print what cooppin reads from a URDF (and D, C, G, J_e at a state).

    Args:
        args: The parsed command line.
    """
    from cooppin.errors import RobotNotFound
    from cooppin.model.arm import Arm
    from cooppin.model.describe import describe_arm, format_description
    from cooppin.scenario.build import robot_hint

    try:
        arm = Arm(args.urdf, ee_frame=args.frame, task=args.task, name="arm", root=args.root)
    except RobotNotFound as exc:
        raise RobotNotFound(f"{exc}{robot_hint(args.urdf)}") from None
    q = float_list(args.q) if args.q else None
    dq = float_list(args.dq) if args.dq else None
    desc = describe_arm(arm, q, dq)
    if args.json:
        try:
            text = json.dumps(desc, allow_nan=False)
        except ValueError:
            raise OptionError("the description holds numbers that are not finite; JSON has none") from None
        print(text)
    else:
        print(format_description(desc, with_state=q is not None or dq is not None))
    return 0


def add_simulate_arguments(p: ArgumentParser) -> None:
    """Options of ``simulate`` added to its parser ``p`` (shared with scripts/simulate.py)."""
    from cooppin.control.registry import controller_names
    from cooppin.plants import DEFAULT_PLANT, PLANTS
    from cooppin.scenario.spec import INITIAL_MODES
    from cooppin.sim.integrators import METHODS

    add_scenario_arguments(p)
    p.add_argument("--controller", default=None, metavar="NAME",
                   help=f"{', '.join(controller_names())} (pid (28), npid (63), cnn (94)), or FILE.py:CLASS "
                        "for your own; default: the scenario's (paper: npid)")
    p.add_argument("--plant", choices=tuple(PLANTS), default=None,
                   help=f"pinocchio (Pinocchio's constrained dynamics of the whole chain), full (the same "
                        f"in numpy) or reduced (eq. 25); default: the scenario's ({DEFAULT_PLANT})")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated time [s] (paper scenario: 6)")
    p.add_argument("--integrator", choices=METHODS, default=None,
                   help="integrator (default: cvode, or the controller's preferred one)")
    p.add_argument("--rtol", type=positive_float, default=None, help="relative tolerance (adaptive integrators)")
    p.add_argument("--atol", type=positive_float, default=None, help="absolute tolerance (adaptive integrators)")
    p.add_argument("--step", type=positive_float, default=None, metavar="S",
                   help="rk4 step, or the largest adaptive step [s]")
    p.add_argument("--log-rate", type=positive_float, default=None, metavar="HZ",
                   help="logged samples per second [Hz] (default: the scenario's, 200)")
    p.add_argument("--initial", choices=INITIAL_MODES, default=None,
                   help="initial q: ik (from x_od(0), default), paper (the paper's vector), q (the scenario's q0)")
    p.add_argument("--urdf", default=None, metavar="PATH",
                   help="replace every arm with this URDF (its only tip link is the end effector)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write the run record (timeseries.csv, summary.json) here")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run record already in --out (the whole folder; without it, refused)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, print only the metrics line")
    add_control_arguments(p)
    view = p.add_argument_group("viewing (meshcat)")
    view.add_argument("--meshcat", action="store_true",
                      help="show the run in a browser tab (server on 127.0.0.1 only) until Ctrl-C; it plays at "
                           "real time, looped, with controls to pause and scrub")
    view.add_argument("--live", action="store_true",
                      help="with --meshcat (implied): stream the scene while the run is simulated, then keep the "
                           "recording to scrub")
    view.add_argument("--replay", default=None, metavar="DIR",
                      help="show a saved run record (with --html: export it); nothing is simulated")
    view.add_argument("--html", default=None, metavar="FILE",
                      help="write one self-contained HTML file of the animated scene (no server, no network)")
    view.add_argument("--at", type=_run_time, default=None, metavar="S",
                      help="open the page paused at this run time [s] (default: play from the start, looped)")
    view.add_argument("--hide", action="append", default=[], metavar="OVERLAY", choices=_OVERLAYS,
                      help="hide an overlay when the page opens (repeatable; the page's panel shows it again): "
                           + ", ".join(_OVERLAYS))
    view.add_argument("--force-scale", type=positive_float, default=None, metavar="M_PER_N",
                      help="arrow length per newton for F_e [m/N] (default: from the run's 90th percentile)")
    view.add_argument("--allow-mesh-dir", action="append", default=[], metavar="DIR",
                      help="also embed meshes from this folder (repeatable; by default only meshes inside each "
                           "URDF's folder or a ROS package it names)")
    view.add_argument("--port", type=_port, default=None,
                      help="meshcat web port, 1-65535 (default: the first free one from 7000)")


#: Overlay names of --hide (cooppin.viz.overlays.Overlays.names(), kept here so that --help imports no viewer).
_OVERLAYS = ("ghost", "desired_path", "trace", "grasp_forces", "internal_forces", "hud", "plots")


def add_control_arguments(p: ArgumentParser) -> None:
    """Options of digital control: each sets a key of the scenario's ``[control]`` table (docs/digital.md).

    Args:
        p: The command's parser, to which its options are added.
    """
    from cooppin.sim.digital import FORCE_LAWS, VELOCITY_ESTIMATES

    g = p.add_argument_group("digital control (the scenario's [control] table; default: continuous, exact sensors)")
    g.add_argument("--control-rate", dest="rate_hz", type=float, default=None, metavar="HZ",
                   help="sample the controller at HZ with a zero-order hold (0: continuous)")
    g.add_argument("--delay", dest="delay_samples", type=int, default=None, metavar="N",
                   help="computation delay: a command acts N samples after its reading")
    g.add_argument("--encoder-counts", dest="encoder_counts_per_rev", type=int, default=None, metavar="N",
                   help="joint encoders of N counts per revolution")
    g.add_argument("--velocity", dest="velocity", choices=VELOCITY_ESTIMATES, default=None,
                   help="joint-velocity estimate (default exact)")
    g.add_argument("--velocity-cutoff", dest="velocity_cutoff_hz", type=float, default=None, metavar="HZ",
                   help="cutoff of the filtered velocity estimate")
    g.add_argument("--ft-noise", dest="ft_noise", type=float, nargs=2, default=None, metavar=("N", "NM"),
                   help="wrist F/T sensor noise: force [N] and torque [N m] standard deviations")
    g.add_argument("--ft-cutoff", dest="ft_cutoff_hz", type=float, default=None, metavar="HZ",
                   help="first-order low-pass cutoff of the wrist F/T sensors")
    g.add_argument("--torque-limit", dest="torque_limit", default=None, metavar="LIMITS",
                   help="joint torque limits: 'urdf' (each joint's effort), one value, or one per joint")
    g.add_argument("--force-law", dest="force_law", choices=FORCE_LAWS, default=None,
                   help="sampled internal-force feedback: the paper's (35) or its integral form")
    g.add_argument("--force-integral-rate", dest="force_integral_rate", type=float, default=None, metavar="PER_S",
                   help="rate w_I [1/s] of the integral internal-force law")
    g.add_argument("--seed", dest="seed", type=int, default=None, metavar="N", help="seed of the sensor noise")
    g.add_argument("--noise", dest="noise", action="store_true", default=None,
                   help="sensors typical of a lab arm where the scenario names none (docs/digital.md)")


#: The options of :func:`add_control_arguments` that are ``[control]`` keys as they are.
_CONTROL_KEYS = ("rate_hz", "delay_samples", "encoder_counts_per_rev", "velocity", "velocity_cutoff_hz",
                 "ft_cutoff_hz", "force_law", "force_integral_rate", "seed", "noise")


def control_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ``control.*`` overrides the digital-control options ask for.

    Args:
        args: The parsed command line.
    """
    out = {f"control.{key}": getattr(args, key) for key in _CONTROL_KEYS if getattr(args, key, None) is not None}
    if getattr(args, "ft_noise", None) is not None:
        out["control.ft_force_std"], out["control.ft_torque_std"] = args.ft_noise
    limit = getattr(args, "torque_limit", None)
    if limit is not None:
        values = limit if limit.strip() == "urdf" else float_list([limit])
        out["control.torque_limit"] = values if isinstance(values, str) or len(values) > 1 else values[0]
    return out


def _port(text: str) -> int:
    """Argparse type: ``text`` as a TCP port, 1-65535."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a port number 1-65535, got {text!r}") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number 1-65535, got {value}")
    return value


def _run_time(text: str) -> float:
    """Argparse type: ``text`` as a run time >= 0 [s]."""
    import argparse

    from cooppin.cli import finite_float

    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0 s")
    return value


def _overlays(args: argparse.Namespace) -> Overlays:
    import dataclasses

    from cooppin.viz.overlays import Overlays

    overlays = Overlays().without(args.hide)
    if args.force_scale is not None:
        overlays = dataclasses.replace(overlays, force_scale=args.force_scale)
    return overlays


class _Viewing:
    """The viewing options of one command, checked before anything is simulated, and what they show."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.overlays = _overlays(args)
        self.live: LiveView | None = None
        if args.live and args.replay:
            raise OptionError("--live streams a run while it is simulated; --replay shows a saved one")
        if args.live and args.html:
            raise OptionError("--live shows the run in a browser tab; export the record with --replay DIR --html")
        serves = args.meshcat or args.live or (args.replay and not args.html)
        if serves and args.port is not None:  # a taken port is refused now, not after the simulation
            from cooppin.viz.server import check_port_free

            check_port_free(args.port)

    def check(self, system: CooperativeSystem, duration: float) -> None:
        """--at within the run, and every mesh the page would embed allowed and readable (one line if not)."""
        from cooppin.viz.meshes import check_meshes

        if self.args.at is not None and self.args.at > duration + 1e-9:
            raise OptionError(f"--at {self.args.at:g} s is past the end of the run ({duration:g} s)")
        check_meshes(system, self.args.allow_mesh_dir)

    def simulate(self, opts: RunOptions, **kwargs: Any) -> tuple[Any, ...]:
        """``cooppin.runner.simulate(opts, **kwargs)``, the viewer's checks made first (and --live streaming)."""
        from cooppin.runner import prepare, run_prepared

        run = prepare(opts)
        self.check(run.system, run.duration)
        if not self.args.live:
            return run_prepared(run, **kwargs)
        from cooppin.viz.live import LiveView

        self.live = LiveView(run, self.overlays, port=self.args.port, mesh_dirs=self.args.allow_mesh_dir,
                             run_prepared=run_prepared)
        return self.live.simulate(**kwargs)

    def show(self, record_dir: Any, system: CooperativeSystem | None = None, interrupted: bool = False) -> None:
        """--html and --meshcat for a written run record."""
        from cooppin.viz.export import export_html
        from cooppin.viz.live import show_live

        args = self.args
        if self.live is not None:
            self.live.finish(record_dir, at_time=args.at, interrupted=interrupted)
            return
        if system is None:
            from cooppin.record import load_record
            from cooppin.viz.record_system import system_from_record

            record = load_record(record_dir)
            system = system_from_record(record)
            self.check(system, float(record.t[-1] - record.t[0]) if record.t.size else 0.0)
            record_dir = record
        if args.html:
            path = export_html(record_dir, args.html, system=system, overlays=self.overlays, at_time=args.at,
                               mesh_dirs=args.allow_mesh_dir)
            print(f"cooppin: wrote {path} (open it in any browser: it plays at once; space pauses)")
        if args.meshcat or (args.replay and not args.html):  # --replay DIR --html FILE only exports
            show_live(record_dir, system=system, overlays=self.overlays, port=args.port, at_time=args.at,
                      mesh_dirs=args.allow_mesh_dir)

    def close(self) -> None:
        if self.live is not None:
            self.live.close()


def _view(args: argparse.Namespace, record_dir: str, system: CooperativeSystem | None = None) -> None:
    """--html and --meshcat for a written run record (--replay)."""
    _Viewing(args).show(record_dir, system)


def simulate_command(args: argparse.Namespace) -> int:
    """Run one simulation from parsed arguments and print the metrics.

    Args:
        args: The parsed command line.

    Returns:
        The exit code: 3 if the run stopped early (130 after Ctrl-C, 143 after SIGTERM,
        the record written in both).
    """
    if args.replay:
        _view(args, args.replay)
        return 0
    args.meshcat = args.meshcat or args.live
    viewing = args.meshcat or args.html
    viewer = _Viewing(args) if viewing else None  # fail on a bad viewing option before simulating
    if args.overwrite and not args.out:
        raise OptionError("--overwrite replaces the record in --out: give --out DIR")
    scratch = tempfile.TemporaryDirectory(prefix="cooppin-run-") if viewing and not args.out else None
    try:  # the scratch record goes, however the command ends (an error, Ctrl-C, SIGTERM)
        return _simulate(args, scratch, viewer)
    finally:
        if scratch is not None:
            scratch.cleanup()


def _simulate(args: argparse.Namespace, scratch: tempfile.TemporaryDirectory[str] | None,
              viewer: _Viewing | None = None) -> int:
    from cooppin.runner import RunOptions, simulate

    out = args.out if args.out or scratch is None else scratch.name
    viewing = args.meshcat or args.html
    opts = RunOptions(
        scenario=args.scenario, case=args.case, initial=args.initial, controller=args.controller, plant=args.plant,
        duration=args.duration, integrator=args.integrator, rtol=args.rtol, atol=args.atol, step=args.step,
        urdf=args.urdf, log_rate=args.log_rate, overrides=control_overrides(args),
    )
    run, result, info = (simulate if viewer is None else viewer.simulate)(
        opts, out=out, progress=False if args.quiet else None, overwrite=bool(args.overwrite or scratch is not None))
    m = info["metrics"]
    if not args.quiet:
        sc = run.scenario
        d = run.digital
        how = (f"sampled at {d.rate_hz:g} Hz (delay {d.delay_samples}), RK4 between samples" if d.sampled
               else f"integrator {run.integrator.method}")
        print(f"scenario {sc.name} case {sc.case}: {run.controller.name} on the {run.plant.name} plant, "
              f"{run.duration:g} s, {how}")
        print(f"status: {info['status']}")
        jacobians = result.extra.get("njev", 0)
        batches = f" and {jacobians} Jacobians (one batch of states each)" if jacobians else ""
        print(f"wall time {result.wall_time_s:.3f} s, {result.nfev} evaluations{batches}, "
              f"max constraint violation {result.max_closure_position:.2e}")
        if args.out:
            print(f"record: {args.out}")
        per_state = result.extra.get("per_state")
        if per_state:  # the one line that says a controller ran once per state, and what that cost
            print(f"cooppin: note: controller {run.controller.label()!r} ran once per state of each batch "
                  f"({per_state['states']} calls, {per_state['seconds']:.2f} s of the {result.wall_time_s:.2f} s "
                  "run): it does not set supports_batch (docs/custom-controller.md, Batches)", file=sys.stderr)
    if m["ISE"] is not None:
        partial = f"  (partial: over the first {info['metrics_over_s']:.6g} s only)" if info["metrics_partial"] else ""
        print(f"ISE {m['ISE']:.6g}  IAE {m['IAE']:.6g}  ITAE {m['ITAE']:.6g}{partial}")
    elif not args.quiet:
        print(f"ISE, IAE, ITAE: none ({result.t.size} logged sample{'' if result.t.size == 1 else 's'}; "
              "the integrals need two)")
    terminated = result.status == "interrupted" and int(result.extra.get("exit_code", 130)) == 143
    if viewer is not None and viewing and not terminated:  # SIGTERM asks the process to end: no viewer starts
        viewer.show(out, system=run.system, interrupted=result.status == "interrupted")
    elif viewer is not None:
        viewer.close()
    if result.status == "interrupted":
        kept = f"; the record in {args.out} keeps the {result.t.size} samples before it" if args.out else ""
        print(f"cooppin: {one_line(result.message)}{kept}", file=sys.stderr)
        return int(result.extra.get("exit_code", 130))
    if not result.ok:
        if result.extra.get("user_traceback"):  # the user's controller raised: their own frames first
            print(result.extra["user_traceback"], file=sys.stderr)
        print(f"cooppin: error: run {one_line(info['status'])}", file=sys.stderr)
        return 3
    return 0


def add_describe_arguments(d: ArgumentParser) -> None:
    """Options of ``describe``.

    Args:
        d: The command's parser, to which its options are added.
    """
    d.add_argument("urdf", help="URDF path, shipped URDF name (planar_3r) or example-robot-data robot (ur5)")
    d.add_argument("--frame", default=None, help="end-effector frame (link or fixed joint); default: the robot's")
    d.add_argument("--root", default=None, help="link the chain starts at (one arm of a dual-arm robot); "
                   "default: the URDF's root")
    d.add_argument("--task", choices=("planar", "spatial"), default="planar", help="task space (default planar)")
    d.add_argument("--q", nargs="+", metavar="RAD", help="joint positions [rad or m], spaces or commas")
    d.add_argument("--dq", nargs="+", metavar="RAD/S", help="joint velocities [rad/s or m/s]")
    d.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
