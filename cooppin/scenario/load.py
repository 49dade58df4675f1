"""Read and write scenario TOML files.

A scenario TOML file is read (stdlib ``tomllib``) into a validated :class:`Scenario`,
and a resolved scenario is written back into the same layout.

:func:`scenario_from_dict` is the one reader of that layout (a parsed TOML
file, or the resolved scenario a run record holds) and :func:`scenario_to_dict`
its one writer: a resolved scenario has its case chosen (the trajectory and
the paper's vector inline) and every default filled in, so that
``scenario_from_dict(scenario_to_dict(s))`` gives ``s`` back.

Every problem is a one-line :class:`~cooppin.errors.ScenarioError` naming the
file and the key: unknown keys (with the known ones listed), wrong types or
shapes, non-finite numbers, values out of range. Relative paths in a scenario
file (URDFs, controller files) are taken relative to that file.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cooppin.errors import OptionError, ScenarioError, name_list
from cooppin.model.task_space import TASK_SPACES, task_space
from cooppin.plants import PLANTS
from cooppin.resources import shipped_toml
from cooppin.scenario.overrides import flatten
from cooppin.scenario.spec import (
    ELBOW_CHOICES,
    INITIAL_MODES,
    NULL_KD,
    NULL_KP,
    ArmSpec,
    InitialSpec,
    PayloadSpec,
    Scenario,
    SimulationSpec,
)
from cooppin.scenario.table import TableReader
from cooppin.scenario.table import is_number as _is_number
from cooppin.scenario.table import shown as _shown
from cooppin.sim.disturbances import disturbance_from_dict
from cooppin.sim.trajectories import trajectory_from_dict
from cooppin.suggest import did_you_mean
from cooppin.system.closed_chain import PROXIMAL_MU_MAX

#: Largest scenario file read [bytes] (a scenario is a few kilobytes of text).
MAX_SCENARIO_BYTES = 4 * 1024 * 1024
#: Ranges of the scenario's physical values (what a robot cell can hold; beyond them double
#: precision, IK and the integrators fail before any physics does). Lengths [m]:
MAX_LENGTH = 1e3
#: Angles [rad] (base_rpy, grasp_rpy) and joint positions (q0, q_seed) [rad or m].
MAX_ANGLE = 1e3
#: Largest |angle| of an orientation (base_rpy, grasp_rpy) [rad]: beyond a full turn, the number is
#: almost surely in degrees (180.0 for pi).
MAX_TURN = 2 * math.pi
#: Masses [kg] and inertias [kg m^2] of the payload.
MAX_MASS = 1e6
#: Largest null-space gain of a redundant arm (null_kp [N m/rad], null_kd [N m s/rad]).
MAX_NULL_GAIN = 1e6
#: |g_k| [m/s^2].
MAX_GRAVITY = 1e3
#: Link mass, inertia and centre-of-mass scales: [1 / MAX_SCALE, MAX_SCALE].
MAX_SCALE = 1e6
#: |F_Id| [N, N m].
MAX_WRENCH = 1e9
#: Simulated time [s] and log rate [Hz] (the memory the log takes is bounded when a run is prepared).
MAX_DURATION = 1e7
MAX_LOG_RATE = 1e7
#: Any number in the [trajectory] and [disturbance] tables.
MAX_TABLE_VALUE = 1e6
#: Any number in a [controllers.NAME] gain table.
MAX_GAIN = 1e12
#: Integrator tolerances: rtol in [MIN_RTOL, 1], atol in [MIN_ATOL, MAX_ATOL].
MIN_RTOL = 100 * 2.220446049250313e-16
MIN_ATOL = 1e-14
MAX_ATOL = 1e6
#: Arm names: the prefix of an arm's joints and frames (``name:joint``).
_ARM_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]{0,63}")


def _check_values(where: str, value, limit: float, allow_strings: bool = True) -> None:
    """Check that every number in ``value`` (a scalar, a list, nested lists) is finite and within +-``limit``.

    Strings are accepted only where allowed; booleans and tables never.
    """
    if isinstance(value, list):
        for v in value:
            _check_values(where, v, limit, allow_strings)
        return
    if isinstance(value, str):
        if not allow_strings:
            raise ScenarioError(f"{where} must be a number or a list of numbers, got {value!r}")
        return
    if not _is_number(value):
        raise ScenarioError(f"{where} must be a number or a list of numbers, got {_shown(value)}")
    if not math.isfinite(value):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    if abs(value) > limit:
        raise ScenarioError(f"{where} = {value!r} is out of range (|value| <= {limit:g})")


def _radians(where: str, angles: Any) -> Any:
    """``angles`` [rad], refused beyond a full turn (:data:`MAX_TURN`): such a number is in degrees."""
    for a in angles:
        if abs(a) > MAX_TURN + 1e-9:
            raise ScenarioError(f"{where} holds {a:g}, more than a full turn (2 pi): radians expected "
                                f"({a:g} degrees is {math.radians(a):.6g} rad)")
    return angles


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario path, or the name of a shipped scenario (``"paper"``)."""
    path, shipped = shipped_toml(spec, "scenarios")
    if path is not None:
        return path
    raise ScenarioError(f"{spec!r} is not a file nor a shipped scenario; shipped: {', '.join(shipped)}"
                        f"{did_you_mean(spec, shipped)}")


def load_scenario(spec: str | Path, case: str | int | None = None, initial: str | None = None) -> Scenario:
    """Read, validate and resolve a scenario.

    Args:
        spec: A TOML path or a shipped scenario name.
        case: Which ``[cases.N]`` to use (default: ``scenario.default_case``).
        initial: Override of ``initial.mode`` (``"ik"``, ``"paper"``, ``"q"``).

    Raises:
        ScenarioError: For any invalid content (one line, naming file and key).
    """
    path = resolve_scenario_path(spec)
    if not path.exists():
        raise ScenarioError(f"{path}: scenario file not found")
    if not path.is_file():
        raise ScenarioError(f"{path}: not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{path}: {size} bytes, more than the {MAX_SCENARIO_BYTES} a scenario file may have")
        raw = tomllib.loads(path.read_bytes().decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    except RecursionError:
        raise ScenarioError(f"{path}: invalid TOML: nested too deeply") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return scenario_from_dict(raw, source=path, case=case, initial=initial)


def scenario_from_dict(raw: Mapping, source: str | Path | None = None, case: str | int | None = None,
                       initial: str | None = None) -> Scenario:
    """A validated :class:`Scenario` from the layout of a scenario file.

    Explained at the top of ``cooppin/scenario/load.py``.

    Args:
        raw: The parsed file, or :func:`scenario_to_dict`'s output.
        source: The file it came from (names it in errors; relative paths start there).
        case: Which ``[cases.N]`` to use, as for :func:`load_scenario`.
        initial: Override of ``initial.mode``, as for :func:`load_scenario`.
    """
    path = None if source is None else Path(source)
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{'' if path is None else f'{path}: '}a scenario is a table, got {type(raw).__name__}")
    try:
        return _build(path, dict(raw), case, initial)
    except ScenarioError as exc:
        if path is None:
            raise
        msg = str(exc).replace(f"{path}: ", "")  # named once, in front (nested readers name it too)
        raise ScenarioError(f"{path}: {msg}") from None


def _drop_none(table: dict) -> dict:
    return {k: v for k, v in table.items() if v is not None}


def scenario_to_dict(scenario: Scenario) -> dict:
    """The resolved ``scenario`` in the layout of a scenario file (TOML- and JSON-ready)."""
    sc = scenario
    inertia = sc.payload.inertia
    if isinstance(inertia, (tuple, list)) and inertia and isinstance(inertia[0], (tuple, list)):
        inertia = [float(v) for row in inertia for v in row]
    elif isinstance(inertia, (tuple, list)):
        inertia = [float(v) for v in inertia]
    arms = []
    for a in sc.arms:
        arms.append(_drop_none({
            "name": a.name, "robot": a.robot, "ee_frame": a.ee_frame, "base_xyz": list(a.base_xyz),
            "base_rpy": list(a.base_rpy), "grasp_xyz": list(a.grasp_xyz), "grasp_rpy": list(a.grasp_rpy),
            "elbow": a.elbow, "q_seed": None if a.q_seed is None else list(a.q_seed),
            "link_mass_scale": a.link_mass_scale, "link_inertia_scale": a.link_inertia_scale,
            "link_com_scale": a.link_com_scale, "root": a.root, "locked": dict(a.locked) or None,
            "q_rest": None if a.q_rest is None else list(a.q_rest),
            # the gains only where they differ from the defaults (run ids of older studies stay)
            "null_kp": None if a.null_kp == NULL_KP else a.null_kp,
            "null_kd": None if a.null_kd == NULL_KD else a.null_kd,
        }))
    return _drop_none({
        "scenario": _drop_none({"name": sc.name, "task": sc.task, "gravity": list(sc.gravity), "case": sc.case}),
        "payload": {"mass": sc.payload.mass, "inertia": inertia, "size": list(sc.payload.size)},
        "arms": arms,
        "initial": _drop_none({"mode": sc.initial.mode,
                               "q0": None if sc.initial.q0 is None else list(sc.initial.q0),
                               "paper_q0": None if sc.paper_q0 is None else list(sc.paper_q0)}),
        "trajectory": dict(sc.trajectory),
        "simulation": {"duration": sc.simulation.duration, "plant": sc.simulation.plant,
                       "controller": sc.simulation.controller, "log_rate": sc.simulation.log_rate,
                       "proximal_mu": sc.simulation.proximal_mu},
        "integrator": dict(sc.integrator),
        "disturbance": dict(sc.disturbance),
        "controllers": {k: dict(v) for k, v in sc.controllers.items()},
        "internal_force": {} if sc.F_Id is None else {"F_Id": list(sc.F_Id)},
        "truth": dict(sc.truth),
        "control": dict(sc.control) or None,  # absent when continuous (run ids of older studies stay)
    })


def _joint_vector(table: TableReader, where: str, key: str, n: int, m: int) -> tuple[float, ...] | None:
    """Stacked joint positions [rad]: at least n per arm (the exact count is checked against the built arms)."""
    values = table.vector(key, None, required=False, limit=MAX_ANGLE)
    if values is not None and len(values) < n * m:
        raise ScenarioError(f"{where}.{key} has {len(values)} values; {m} arms in a {n}-D task have at least "
                            f"{n * m} joints in all")
    return values


def _locked_joints(where: str, table) -> tuple[tuple[str, float], ...]:
    """A ``locked`` table (joint name -> position [rad or m]) as sorted pairs."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table of joint name = position, got {_shown(table)}")
    out = []
    for name, value in table.items():
        if not _is_number(value) or not abs(value) <= MAX_ANGLE:
            raise ScenarioError(f"{where}.{name} must be a finite position (|value| <= {MAX_ANGLE:g}), "
                                f"got {_shown(value)}")
        out.append((str(name), float(value)))
    return tuple(sorted(out))


def _relative_to(path: Path | None, text: str) -> str:
    """A relative file path in a scenario, taken relative to the scenario's folder."""
    p = Path(text).expanduser()
    if path is None or p.is_absolute():
        return str(p) if text.startswith("~") else text
    return str((path.parent / p).resolve())


def _looks_like_path(text: str) -> bool:
    return text.lower().endswith((".urdf", ".xml")) or "/" in text or "\\" in text


#: Most arms a scenario may hold.
MAX_ARMS = 64


def _kind_table(where: str, table: Mapping, build) -> None:
    """Check a ``kind = ...`` table (trajectory, disturbance).

    The kind must be a string, every other value a finite number (or a list of them) in range;
    then the builder's own checks run, named ``where``.
    """
    for key, value in table.items():
        if key == "kind":
            if not isinstance(value, str):
                raise ScenarioError(f"{where}.kind must be a string, got {_shown(value)}")
            continue
        _check_values(f"{where}.{key}", value, MAX_TABLE_VALUE, allow_strings=False)
    try:
        build(dict(table))
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _integrator_table(table) -> dict:
    """The [integrator] table: known keys, a method name, tolerances and a step in range."""
    from cooppin.sim.integrators import METHODS

    it = TableReader("[integrator]", table)
    out = {}
    method = it.string("method", required=False, choices=METHODS)
    if method is not None:
        out["method"] = method
    for key, lo, hi in (("rtol", MIN_RTOL, 1.0), ("atol", MIN_ATOL, MAX_ATOL), ("step", 0.0, MAX_DURATION)):
        value = it.number(key, required=False, lo=lo, hi=hi)
        if value is not None:
            out[key] = value
    it.done()
    return out


def _control_table(table) -> dict:
    """The [control] table (digital control), checked by :class:`~cooppin.sim.digital.DigitalControl`."""
    from cooppin.sim.digital import DigitalControl

    if not isinstance(table, Mapping):
        raise ScenarioError("[control] must be a table")
    try:
        DigitalControl.from_dict(table)
    except OptionError as exc:
        raise ScenarioError(str(exc).replace("control.", "[control].")) from None
    return dict(table)


def _build(path: Path | None, raw: dict, case, initial_override) -> Scenario:
    top = TableReader("top level", raw)
    head = TableReader("[scenario]", top.table("scenario"))
    name = head.string("name")
    task = head.string("task", choices=tuple(TASK_SPACES))
    gravity = head.vector("gravity", 3, limit=MAX_GRAVITY)
    default_case = head.value("default_case")
    label = head.value("case")  # a resolved scenario's chosen case
    for key, value in (("default_case", default_case), ("case", label)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, str))):
            raise ScenarioError(f"[scenario].{key} must be a case name or number, got {_shown(value)}")
    head.done()
    space = task_space(task)
    n = space.dim

    pt = TableReader("[payload]", top.table("payload"))
    mass = pt.number("mass", required=True, positive=True, hi=MAX_MASS)
    if space.inertia_sizes is None:
        inertia = pt.number("inertia", required=True, positive=True, hi=MAX_MASS)
    else:
        try:
            inertia = space.inertia_from_values(pt.vector("inertia", space.inertia_sizes, limit=MAX_MASS))
        except ValueError as exc:
            raise ScenarioError(f"[payload].inertia {exc}") from None
    size = pt.vector("size", 3, required=False, default=[1.0, 0.05, 0.05], limit=MAX_LENGTH, positive=True)
    pt.done()
    payload = PayloadSpec(mass=mass, inertia=inertia, size=size)

    arms_raw = top.value("arms", required=True)
    if not isinstance(arms_raw, list) or not arms_raw:
        raise ScenarioError("[[arms]] must list at least one arm")
    if len(arms_raw) > MAX_ARMS:
        raise ScenarioError(f"[[arms]] lists {len(arms_raw)} arms; cooppin takes at most {MAX_ARMS}")
    arms = []
    scale: dict[str, Any] = {"required": False, "default": 1.0, "positive": True, "lo": 1.0 / MAX_SCALE,
                             "hi": MAX_SCALE}
    for k, entry in enumerate(arms_raw, start=1):
        at = TableReader(f"[[arms]] #{k}", entry)
        robot = at.string("robot")
        if not robot:
            raise ScenarioError(f"[[arms]] #{k}.robot is empty")
        arm_name = at.string("name", required=False, default=f"arm{k}")
        if not _ARM_NAME.fullmatch(arm_name):
            raise ScenarioError(f"[[arms]] #{k}.name = {arm_name!r}: a name is 1 to 64 letters, digits, '_', '.' "
                                "or '-' (it prefixes the arm's joints and frames)")
        q_seed = at.vector("q_seed", None, required=False, limit=MAX_ANGLE)
        if q_seed is not None and len(q_seed) < n:
            raise ScenarioError(f"[[arms]] #{k}.q_seed has {len(q_seed)} values; a {task} arm has at least {n} "
                                "joints")
        ee_frame = at.string("ee_frame", required=False)
        tip = at.string("tip", required=False)
        if tip is not None and ee_frame is not None and tip != ee_frame:
            raise ScenarioError(f"[[arms]] #{k}: tip = {tip!r} and ee_frame = {ee_frame!r} name two end "
                                "effectors; give one")
        locked = _locked_joints(f"[[arms]] #{k}.locked", at.table("locked", required=False))
        arms.append(
            ArmSpec(
                name=arm_name,
                robot=_relative_to(path, robot) if _looks_like_path(robot) else robot,
                ee_frame=ee_frame if ee_frame is not None else tip,
                base_xyz=at.vector("base_xyz", 3, required=False, default=[0.0, 0.0, 0.0], limit=MAX_LENGTH),
                base_rpy=_radians(f"[[arms]] #{k}.base_rpy", at.vector("base_rpy", 3, required=False,
                                                                        default=[0.0, 0.0, 0.0], limit=MAX_ANGLE)),
                grasp_xyz=at.vector("grasp_xyz", 3, limit=MAX_LENGTH),
                grasp_rpy=_radians(f"[[arms]] #{k}.grasp_rpy", at.vector("grasp_rpy", 3, required=False,
                                                                          default=[0.0, 0.0, 0.0], limit=MAX_ANGLE)),
                elbow=at.string("elbow", required=False, default="outward", choices=ELBOW_CHOICES),
                q_seed=q_seed,
                link_mass_scale=at.number("link_mass_scale", **scale),
                link_inertia_scale=at.number("link_inertia_scale", **scale),
                link_com_scale=at.number("link_com_scale", **scale),
                root=at.string("root", required=False),
                locked=locked,
                q_rest=at.vector("q_rest", None, required=False, limit=MAX_ANGLE),
                null_kp=at.number("null_kp", required=False, default=NULL_KP, lo=0.0, hi=MAX_NULL_GAIN),
                null_kd=at.number("null_kd", required=False, default=NULL_KD, lo=0.0, hi=MAX_NULL_GAIN),
            )
        )
        at.done()
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise ScenarioError(f"arm names must be unique, got {names}")

    # at least n joints per arm; a redundant arm has more (the count is checked against the built arms)
    it = TableReader("[initial]", top.table("initial", required=False) or {})
    mode = it.string("mode", required=False, default="ik", choices=INITIAL_MODES)
    q0 = _joint_vector(it, "[initial]", "q0", n, len(arms))
    paper_q0 = _joint_vector(it, "[initial]", "paper_q0", n, len(arms))  # a resolved scenario's
    it.done()

    trajectory = top.table("trajectory", required=False)
    traj_where = "[trajectory]"
    cases = top.table("cases", required=False)
    chosen = None if label is None else str(label)
    if cases is not None:
        if label is not None or paper_q0 is not None:
            raise ScenarioError("[scenario].case and [initial].paper_q0 belong to resolved scenarios, "
                                "which have no [cases]")
        if not isinstance(cases, Mapping) or not cases:
            raise ScenarioError("[cases] must hold at least one [cases.NAME] table")
        chosen = str(case if case is not None else default_case if default_case is not None else next(iter(cases)))
        if chosen not in cases:
            raise ScenarioError(f"no case {chosen!r}; cases: {name_list(cases)}{did_you_mean(chosen, cases)}")
        ct = TableReader(f"[cases.{chosen}]", cases[chosen])
        case_traj = ct.table("trajectory", required=trajectory is None)
        paper_q0 = _joint_vector(ct, f"[cases.{chosen}]", "paper_q0", n, len(arms))
        ct.done()
        if case_traj is not None:
            traj_where = f"[cases.{chosen}].trajectory"
        trajectory = case_traj if case_traj is not None else trajectory
    elif case is not None and str(case) != chosen:
        raise ScenarioError(f"case {case!r} asked for, but the scenario has no [cases]")
    if trajectory is None:
        raise ScenarioError("no [trajectory] (or [cases.N].trajectory) given")
    if not isinstance(trajectory, Mapping):
        raise ScenarioError(f"{traj_where} must be a table with a kind")
    _kind_table(traj_where, trajectory, trajectory_from_dict)  # validate now, build later

    st = TableReader("[simulation]", top.table("simulation", required=False) or {})
    default_sim = SimulationSpec()
    controller = st.string("controller", required=False, default=default_sim.controller)
    if ".py:" in controller:  # a controller class in a file, relative to the scenario
        file, _, cls = controller.rpartition(":")
        controller = f"{_relative_to(path, file)}:{cls}"
    simulation = SimulationSpec(
        duration=st.number("duration", required=False, default=default_sim.duration, positive=True,
                           hi=MAX_DURATION),
        plant=st.string("plant", required=False, default=default_sim.plant, choices=tuple(PLANTS)),
        controller=controller,
        log_rate=st.number("log_rate", required=False, default=default_sim.log_rate, positive=True,
                           hi=MAX_LOG_RATE),
        proximal_mu=st.number("proximal_mu", required=False, default=default_sim.proximal_mu, positive=True,
                              hi=PROXIMAL_MU_MAX),
    )
    st.done()
    integrator = _integrator_table(top.table("integrator", required=False) or {})
    disturbance = top.table("disturbance", required=False) or {"kind": "paper"}
    if not isinstance(disturbance, Mapping):
        raise ScenarioError("[disturbance] must be a table")
    _kind_table("[disturbance]", disturbance, lambda d: disturbance_from_dict(d, (n,) * len(arms)))
    controllers = top.table("controllers", required=False) or {}
    if not isinstance(controllers, Mapping) or any(not isinstance(v, Mapping) for v in controllers.values()):
        raise ScenarioError("[controllers] must hold [controllers.NAME] tables")
    for cname, table in controllers.items():
        for key, value in table.items():
            where = f"[controllers.{cname}].{key}"
            if isinstance(value, Mapping) or isinstance(value, bool):
                raise ScenarioError(f"{where} must be a number, a list of numbers or a string, got {_shown(value)}")
            _check_values(where, value, MAX_GAIN)
    ft = TableReader("[internal_force]", top.table("internal_force", required=False) or {})
    F_Id = ft.vector("F_Id", n * len(arms), required=False, limit=MAX_WRENCH)
    ft.done()
    control = _control_table(top.table("control", required=False) or {})
    truth_raw = top.table("truth", required=False) or {}
    if not isinstance(truth_raw, Mapping):
        raise ScenarioError("[truth] must be a table of dotted keys")
    truth = flatten(truth_raw)
    top.done()

    if initial_override is not None:
        if initial_override not in INITIAL_MODES:
            raise ScenarioError(f"initial mode {initial_override!r}; choose one of: {', '.join(INITIAL_MODES)}"
                                f"{did_you_mean(initial_override, INITIAL_MODES)}")
        mode = initial_override
    if mode == "paper":
        if paper_q0 is None:
            raise ScenarioError("initial mode 'paper' needs the case's paper_q0")
        q0 = paper_q0
    elif mode == "q" and q0 is None:
        raise ScenarioError("initial mode 'q' needs [initial].q0")
    scenario = Scenario(
        name=name,
        source=path,
        task=task,
        gravity=gravity,
        payload=payload,
        arms=tuple(arms),
        case=chosen,
        trajectory=dict(trajectory),
        initial=InitialSpec(mode=mode, q0=q0 if mode != "ik" else None),
        paper_q0=paper_q0,
        simulation=simulation,
        integrator=dict(integrator),
        disturbance=dict(disturbance),
        controllers={k: dict(v) for k, v in controllers.items()},
        F_Id=F_Id,
        truth=truth,
        control=control,
    )
    if truth:
        scenario.plant_scenario()  # refuse a bad [truth] now, naming this file
    return scenario
