"""``cooppin simulate`` and ``cooppin describe``: one run, and what cooppin reads from a URDF."""

from __future__ import annotations

import json
import sys

from cooppin.cli import ArgumentParser, add_scenario_arguments, float_list, positive_float


def describe_command(args) -> int:
    """Print what cooppin reads from a URDF (and D, C, G, J_e at a state)."""
    from cooppin.model.arm import Arm
    from cooppin.model.describe import describe_arm, format_description

    arm = Arm(args.urdf, ee_frame=args.frame, task=args.task, name="arm")
    q = float_list(args.q) if args.q else None
    dq = float_list(args.dq) if args.dq else None
    desc = describe_arm(arm, q, dq)
    if args.json:
        print(json.dumps(desc))
    else:
        print(format_description(desc, with_state=q is not None or dq is not None))
    return 0


def add_simulate_arguments(p: ArgumentParser) -> None:
    """Options of ``simulate`` (shared with scripts/simulate.py)."""
    from cooppin.control.registry import controller_names
    from cooppin.plants import PLANTS
    from cooppin.scenario.spec import INITIAL_MODES
    from cooppin.sim.integrators import METHODS

    add_scenario_arguments(p)
    p.add_argument("--controller", default=None, metavar="NAME",
                   help=f"{', '.join(controller_names())} (pid (28), npid (63), cnn (94)), or FILE.py:CLASS "
                        "for your own; default: the scenario's (paper: npid)")
    p.add_argument("--plant", choices=tuple(PLANTS), default=None,
                   help="full (all joints, grasps as constraints) or reduced (eq. 25); default full")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated time [s] (paper scenario: 6)")
    p.add_argument("--integrator", choices=METHODS, default=None,
                   help="integrator (default: lsoda, or the controller's preferred one)")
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
    p.add_argument("--quiet", action="store_true", help="no progress bar, print only the metrics line")
    view = p.add_argument_group("viewing (meshcat)")
    view.add_argument("--meshcat", action="store_true",
                      help="show the run in a browser tab (server on 127.0.0.1 only) until Ctrl-C")
    view.add_argument("--replay", default=None, metavar="DIR",
                      help="show a saved run record (with --html: export it); nothing is simulated")
    view.add_argument("--html", default=None, metavar="FILE",
                      help="write one self-contained HTML file of the animated scene (no server, no network)")
    view.add_argument("--hide", action="append", default=[], metavar="OVERLAY",
                      choices=("ghost", "desired_path", "trace", "grasp_forces", "internal_forces", "labels"),
                      help="switch an overlay off (repeatable): ghost, desired_path, trace, grasp_forces, "
                           "internal_forces, labels")
    view.add_argument("--force-scale", type=positive_float, default=None, metavar="M_PER_N",
                      help="arrow length per newton for F_e [m/N] (default: automatic)")
    view.add_argument("--port", type=int, default=None, help="meshcat web port (default: first free from 7000)")


def _overlays(args):
    import dataclasses

    from cooppin.viz.scene import Overlays

    overlays = Overlays().without(args.hide)
    if args.force_scale is not None:
        overlays = dataclasses.replace(overlays, force_scale=args.force_scale)
    return overlays


def _view(args, record_dir, system=None) -> None:
    """--html and --meshcat for a written run record."""
    from cooppin.viz.scene import export_html, show_live

    overlays = _overlays(args)
    if args.html:
        path = export_html(record_dir, args.html, system=system, overlays=overlays)
        print(f"cooppin: wrote {path} (open it in any browser)")
    if args.meshcat or (args.replay and not args.html):  # --replay DIR --html FILE only exports
        show_live(record_dir, system=system, overlays=overlays, port=args.port)


def simulate_command(args) -> int:
    """Run one simulation from parsed arguments; print the metrics; exit 3 if it stopped early."""
    import tempfile

    from cooppin.runner import RunOptions, simulate

    if args.replay:
        _view(args, args.replay)
        return 0
    viewing = args.meshcat or args.html
    if viewing:
        _overlays(args)  # fail on a bad overlay option before simulating
    scratch = tempfile.TemporaryDirectory(prefix="cooppin-run-") if viewing and not args.out else None
    out = args.out if args.out or scratch is None else scratch.name

    opts = RunOptions(
        scenario=args.scenario, case=args.case, initial=args.initial, controller=args.controller, plant=args.plant,
        duration=args.duration, integrator=args.integrator, rtol=args.rtol, atol=args.atol, step=args.step,
        urdf=args.urdf, log_rate=args.log_rate,
    )
    run, result, info = simulate(opts, out=out, progress=False if args.quiet else None)
    m = info["metrics"]
    if not args.quiet:
        sc = run.scenario
        print(f"scenario {sc.name} case {sc.case}: {run.controller.name} on the {run.plant.name} plant, "
              f"{run.duration:g} s, integrator {run.integrator.method}")
        print(f"status: {info['status']}")
        jacobians = result.extra.get("njev", 0)
        batches = f" and {jacobians} Jacobians (one batch of states each)" if jacobians else ""
        print(f"wall time {result.wall_time_s:.3f} s, {result.nfev} evaluations{batches}, "
              f"max constraint violation {result.max_closure_position:.2e}")
        if args.out:
            print(f"record: {args.out}")
    if m["ISE"] is not None:
        print(f"ISE {m['ISE']:.6g}  IAE {m['IAE']:.6g}  ITAE {m['ITAE']:.6g}")
    if viewing:
        try:
            _view(args, out, system=run.system)
        finally:
            if scratch is not None:
                scratch.cleanup()
    if result.status == "interrupted":
        kept = f"; the record in {args.out} keeps the {result.t.size} samples before it" if args.out else ""
        print(f"cooppin: {result.message}{kept}", file=sys.stderr)
        return int(result.extra.get("exit_code", 130))
    if not result.ok:
        print(f"cooppin: error: run {info['status']}", file=sys.stderr)
        return 3
    return 0




def add_describe_arguments(d: ArgumentParser) -> None:
    """Options of ``describe``."""
    d.add_argument("urdf", help="URDF path, shipped URDF name (planar_3r) or example-robot-data robot (ur5)")
    d.add_argument("--frame", default=None, help="end-effector frame (link or fixed joint); default: the robot's")
    d.add_argument("--task", choices=("planar", "spatial"), default="planar", help="task space (default planar)")
    d.add_argument("--q", nargs="+", metavar="RAD", help="joint positions [rad or m], spaces or commas")
    d.add_argument("--dq", nargs="+", metavar="RAD/S", help="joint velocities [rad/s or m/s]")
    d.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
