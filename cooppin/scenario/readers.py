"""One reader per table of a scenario file: each checks its table's keys, types and ranges.

A reader takes the parsed table (and what it depends on: the task dimension, the arm count,
the scenario's file for relative paths) and returns the part of the scenario it describes.
:func:`~cooppin.scenario.spec.scenario_from_dict` calls them in the file's order. Every
problem is one :class:`~cooppin.errors.ScenarioError` line naming the table and the key.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cooppin.errors import OptionError, ScenarioError, name_list
from cooppin.model.task_space import TASK_SPACES, task_space
from cooppin.plants import PLANTS
from cooppin.scenario.keys import flatten
from cooppin.scenario.parts import (
    ELBOW_CHOICES,
    INITIAL_MODES,
    NULL_KD,
    NULL_KP,
    ArmSpec,
    InitialSpec,
    PayloadSpec,
    SimulationSpec,
)
from cooppin.scenario.table import TableReader, shown
from cooppin.scenario.values import (
    ARM_NAME,
    MAX_ANGLE,
    MAX_ARMS,
    MAX_ATOL,
    MAX_DURATION,
    MAX_GAIN,
    MAX_GRAVITY,
    MAX_LENGTH,
    MAX_LOG_RATE,
    MAX_MASS,
    MAX_NULL_GAIN,
    MAX_SCALE,
    MAX_WRENCH,
    MIN_ATOL,
    MIN_RTOL,
    check_values,
    joint_vector,
    kind_table,
    locked_joints,
    looks_like_path,
    radians,
    relative_to,
)
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import disturbance_from_dict
from cooppin.sim.integrators import METHODS
from cooppin.sim.trajectories import trajectory_from_dict
from cooppin.suggest import did_you_mean
from cooppin.system.closed_chain import PROXIMAL_MU_MAX


def read_integrator(table: object) -> dict[str, Any]:
    """The ``[integrator]`` table: known keys, a method name, tolerances and a step in range.

    Args:
        table: The parsed table.
    """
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


def read_control(table: object) -> dict[str, Any]:
    """The ``[control]`` table (digital control), checked by :class:`~cooppin.sim.digital.DigitalControl`.

    Args:
        table: The parsed table.
    """
    if not isinstance(table, Mapping):
        raise ScenarioError("[control] must be a table")
    try:
        DigitalControl.from_dict(table)
    except OptionError as exc:
        raise ScenarioError(str(exc).replace("control.", "[control].")) from None
    return dict(table)


@dataclass(frozen=True)
class Head:
    """The ``[scenario]`` table: name, task, gravity, and the case asked for (default) or chosen (resolved).

    Attributes:
        name: Scenario name.
        task: ``"planar"`` or ``"spatial"``.
        gravity: Gravity vector [m/s^2].
        default_case: ``default_case`` (a file with ``[cases]``), or None.
        label: ``case``, a resolved scenario's chosen case, or None.
    """

    name: str
    task: str
    gravity: tuple[float, float, float]
    default_case: str | int | None
    label: str | int | None

    @property
    def n(self) -> int:
        """The task dimension (3 planar, 6 spatial)."""
        return task_space(self.task).dim


def read_head(table: object) -> Head:
    """The ``[scenario]`` table.

    Args:
        table: The parsed table.
    """
    head = TableReader("[scenario]", table)
    name = head.string("name")
    task = head.string("task", choices=tuple(TASK_SPACES))
    gravity = head.vector("gravity", 3, limit=MAX_GRAVITY)
    default_case = head.value("default_case")
    label = head.value("case")  # a resolved scenario's chosen case
    for key, value in (("default_case", default_case), ("case", label)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, str))):
            raise ScenarioError(f"[scenario].{key} must be a case name or number, got {shown(value)}")
    head.done()
    return Head(name, task, gravity, default_case, label)


def read_payload(table: object, task: str) -> PayloadSpec:
    """The ``[payload]`` table: mass, inertia (its shape follows the task) and drawn size.

    Args:
        table: The parsed table.
        task: The scenario's task (``"planar"``, ``"spatial"``).
    """
    space = task_space(task)
    pt = TableReader("[payload]", table)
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
    return PayloadSpec(mass=mass, inertia=inertia, size=size)


#: The link scales' reading: optional, 1 by default, within [1 / MAX_SCALE, MAX_SCALE].
_SCALE: dict[str, Any] = {"required": False, "default": 1.0, "positive": True, "lo": 1.0 / MAX_SCALE,
                          "hi": MAX_SCALE}


def _arm_identity(at: TableReader, k: int, head: Head) -> tuple[str, str, tuple[float, ...] | None]:
    """An arm's robot, name and IK seed (checked in that order)."""
    robot = at.string("robot")
    if not robot:
        raise ScenarioError(f"[[arms]] #{k}.robot is empty")
    arm_name = at.string("name", required=False, default=f"arm{k}")
    if not ARM_NAME.fullmatch(arm_name):
        raise ScenarioError(f"[[arms]] #{k}.name = {arm_name!r}: a name is 1 to 64 letters, digits, '_', '.' "
                            "or '-' (it prefixes the arm's joints and frames)")
    q_seed = at.vector("q_seed", None, required=False, limit=MAX_ANGLE)
    if q_seed is not None and len(q_seed) < head.n:
        raise ScenarioError(f"[[arms]] #{k}.q_seed has {len(q_seed)} values; a {head.task} arm has at least "
                            f"{head.n} joints")
    return robot, arm_name, q_seed


def read_arm(entry: object, k: int, head: Head, path: Path | None) -> ArmSpec:
    """One ``[[arms]]`` entry.

    Args:
        entry: The parsed table.
        k: Its place in ``[[arms]]`` (from 1; names it in errors and gives the default name).
        head: The ``[scenario]`` table (the task).
        path: The scenario file (relative URDF paths start at its folder), or None.
    """
    at = TableReader(f"[[arms]] #{k}", entry)
    robot, arm_name, q_seed = _arm_identity(at, k, head)
    ee_frame = at.string("ee_frame", required=False)
    tip = at.string("tip", required=False)
    if tip is not None and ee_frame is not None and tip != ee_frame:
        raise ScenarioError(f"[[arms]] #{k}: tip = {tip!r} and ee_frame = {ee_frame!r} name two end "
                            "effectors; give one")
    locked = locked_joints(f"[[arms]] #{k}.locked", at.table("locked", required=False))
    zero = [0.0, 0.0, 0.0]
    arm = ArmSpec(
        name=arm_name,
        robot=relative_to(path, robot) if looks_like_path(robot) else robot,
        ee_frame=ee_frame if ee_frame is not None else tip,
        base_xyz=at.vector("base_xyz", 3, required=False, default=zero, limit=MAX_LENGTH),
        base_rpy=radians(f"[[arms]] #{k}.base_rpy", at.vector("base_rpy", 3, required=False, default=zero,
                                                               limit=MAX_ANGLE)),
        grasp_xyz=at.vector("grasp_xyz", 3, limit=MAX_LENGTH),
        grasp_rpy=radians(f"[[arms]] #{k}.grasp_rpy", at.vector("grasp_rpy", 3, required=False, default=zero,
                                                                 limit=MAX_ANGLE)),
        elbow=at.string("elbow", required=False, default="outward", choices=ELBOW_CHOICES),
        q_seed=q_seed,
        link_mass_scale=at.number("link_mass_scale", **_SCALE),
        link_inertia_scale=at.number("link_inertia_scale", **_SCALE),
        link_com_scale=at.number("link_com_scale", **_SCALE),
        root=at.string("root", required=False),
        locked=locked,
        q_rest=at.vector("q_rest", None, required=False, limit=MAX_ANGLE),
        null_kp=at.number("null_kp", required=False, default=NULL_KP, lo=0.0, hi=MAX_NULL_GAIN),
        null_kd=at.number("null_kd", required=False, default=NULL_KD, lo=0.0, hi=MAX_NULL_GAIN),
    )
    at.done()
    return arm


def read_arms(value: object, head: Head, path: Path | None) -> tuple[ArmSpec, ...]:
    """The ``[[arms]]`` list: 1 to :data:`MAX_ARMS` arms of unique names.

    Args:
        value: The parsed list.
        head: The ``[scenario]`` table (the task).
        path: The scenario file (relative URDF paths start at its folder), or None.
    """
    if not isinstance(value, list) or not value:
        raise ScenarioError("[[arms]] must list at least one arm")
    if len(value) > MAX_ARMS:
        raise ScenarioError(f"[[arms]] lists {len(value)} arms; cooppin takes at most {MAX_ARMS}")
    arms = tuple(read_arm(entry, k, head, path) for k, entry in enumerate(value, start=1))
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise ScenarioError(f"arm names must be unique, got {names}")
    return arms


def read_initial(table: object, n: int, m: int) -> tuple[str, tuple[float, ...] | None, tuple[float, ...] | None]:
    """The ``[initial]`` table: (mode, q0, a resolved scenario's paper_q0).

    Args:
        table: The parsed table.
        n: The task dimension: at least n joints per arm (a redundant arm has more; the count is
            checked against the built arms).
        m: The number of arms.
    """
    it = TableReader("[initial]", table)
    mode = it.string("mode", required=False, default="ik", choices=INITIAL_MODES)
    q0 = joint_vector(it, "[initial]", "q0", n, m)
    paper_q0 = joint_vector(it, "[initial]", "paper_q0", n, m)  # a resolved scenario's
    it.done()
    return mode, q0, paper_q0


@dataclass(frozen=True)
class Case:
    """The case a scenario runs: its name, trajectory table (and where it was read) and paper_q0.

    Attributes:
        chosen: The case's name (None for a scenario without cases).
        trajectory: Its ``[trajectory]`` table.
        paper_q0: The paper's initial vector of the case, or None.
    """

    chosen: str | None
    trajectory: dict[str, Any]
    paper_q0: tuple[float, ...] | None


def read_case(top: TableReader, head: Head, case: str | int | None, paper_q0: tuple[float, ...] | None,
              m: int) -> Case:
    """The case asked for (``[cases.NAME]``, else the resolved one) with its checked trajectory.

    Args:
        top: The file's top level (``[trajectory]`` and ``[cases]`` are read from it).
        head: The ``[scenario]`` table (default and resolved case).
        case: The case asked for (None: ``default_case``, else the first).
        paper_q0: ``[initial].paper_q0`` (a resolved scenario's), or None.
        m: The number of arms.
    """
    trajectory = top.table("trajectory", required=False)
    where = "[trajectory]"
    cases = top.table("cases", required=False)
    chosen = None if head.label is None else str(head.label)
    if cases is not None:
        if head.label is not None or paper_q0 is not None:
            raise ScenarioError("[scenario].case and [initial].paper_q0 belong to resolved scenarios, "
                                "which have no [cases]")
        if not isinstance(cases, Mapping) or not cases:
            raise ScenarioError("[cases] must hold at least one [cases.NAME] table")
        default = head.default_case
        chosen = str(case if case is not None else default if default is not None else next(iter(cases)))
        if chosen not in cases:
            raise ScenarioError(f"no case {chosen!r}; cases: {name_list(cases)}{did_you_mean(chosen, cases)}")
        ct = TableReader(f"[cases.{chosen}]", cases[chosen])
        case_traj = ct.table("trajectory", required=trajectory is None)
        paper_q0 = joint_vector(ct, f"[cases.{chosen}]", "paper_q0", head.n, m)
        ct.done()
        if case_traj is not None:
            where = f"[cases.{chosen}].trajectory"
        trajectory = case_traj if case_traj is not None else trajectory
    elif case is not None and str(case) != chosen:
        raise ScenarioError(f"case {case!r} asked for, but the scenario has no [cases]")
    if trajectory is None:
        raise ScenarioError("no [trajectory] (or [cases.N].trajectory) given")
    if not isinstance(trajectory, Mapping):
        raise ScenarioError(f"{where} must be a table with a kind")
    kind_table(where, trajectory, trajectory_from_dict)  # validate now, build later
    return Case(chosen, dict(trajectory), paper_q0)


def read_simulation(table: object, path: Path | None) -> SimulationSpec:
    """The ``[simulation]`` table: duration, plant, controller, log rate and the Pinocchio plant's damping.

    Args:
        table: The parsed table.
        path: The scenario file (a controller in a ``FILE.py`` is taken relative to it), or None.
    """
    st = TableReader("[simulation]", table)
    default = SimulationSpec()
    controller = st.string("controller", required=False, default=default.controller)
    if ".py:" in controller:  # a controller class in a file, relative to the scenario
        file, _, cls = controller.rpartition(":")
        controller = f"{relative_to(path, file)}:{cls}"
    simulation = SimulationSpec(
        duration=st.number("duration", required=False, default=default.duration, positive=True, hi=MAX_DURATION),
        plant=st.string("plant", required=False, default=default.plant, choices=tuple(PLANTS)),
        controller=controller,
        log_rate=st.number("log_rate", required=False, default=default.log_rate, positive=True, hi=MAX_LOG_RATE),
        proximal_mu=st.number("proximal_mu", required=False, default=default.proximal_mu, positive=True,
                              hi=PROXIMAL_MU_MAX),
    )
    st.done()
    return simulation


def read_disturbance(table: object, n: int, m: int) -> dict[str, Any]:
    """The ``[disturbance]`` table (absent: the paper's), checked by building it.

    Args:
        table: The parsed table, or None.
        n: The task dimension.
        m: The number of arms.
    """
    disturbance = table or {"kind": "paper"}
    if not isinstance(disturbance, Mapping):
        raise ScenarioError("[disturbance] must be a table")
    kind_table("[disturbance]", disturbance, lambda d: disturbance_from_dict(d, (n,) * m))
    return dict(disturbance)


def read_controllers(table: object) -> dict[str, dict[str, Any]]:
    """The ``[controllers.NAME]`` gain tables: numbers, lists of numbers or strings, in range.

    Args:
        table: The parsed ``[controllers]`` table, or None.
    """
    controllers = table or {}
    if not isinstance(controllers, Mapping) or any(not isinstance(v, Mapping) for v in controllers.values()):
        raise ScenarioError("[controllers] must hold [controllers.NAME] tables")
    for cname, gains in controllers.items():
        for key, value in gains.items():
            where = f"[controllers.{cname}].{key}"
            if isinstance(value, Mapping) or isinstance(value, bool):
                raise ScenarioError(f"{where} must be a number, a list of numbers or a string, got {shown(value)}")
            check_values(where, value, MAX_GAIN)
    return {k: dict(v) for k, v in controllers.items()}


def read_internal_force(table: object, n: int, m: int) -> tuple[float, ...] | None:
    """The ``[internal_force]`` table: F_Id, n values per arm, or None.

    Args:
        table: The parsed table.
        n: The task dimension.
        m: The number of arms.
    """
    ft = TableReader("[internal_force]", table)
    F_Id: tuple[float, ...] | None = ft.vector("F_Id", n * m, required=False, limit=MAX_WRENCH)
    ft.done()
    return F_Id


def read_truth(table: object) -> dict[str, Any]:
    """The ``[truth]`` table as dotted keys (nested and quoted keys alike).

    Args:
        table: The parsed table, or None.
    """
    truth = table or {}
    if not isinstance(truth, Mapping):
        raise ScenarioError("[truth] must be a table of dotted keys")
    return flatten(truth)


def initial_spec(mode: str, q0: tuple[float, ...] | None, paper_q0: tuple[float, ...] | None,
                 override: str | None) -> InitialSpec:
    """How the run starts: ``mode`` (or ``override``), with the joint vector the mode needs.

    Args:
        mode: ``[initial].mode``.
        q0: ``[initial].q0``, or None.
        paper_q0: The case's paper_q0, or None.
        override: A mode asked for in place of the file's (None: the file's).
    """
    if override is not None:
        if override not in INITIAL_MODES:
            raise ScenarioError(f"initial mode {override!r}; choose one of: {', '.join(INITIAL_MODES)}"
                                f"{did_you_mean(override, INITIAL_MODES)}")
        mode = override
    if mode == "paper":
        if paper_q0 is None:
            raise ScenarioError("initial mode 'paper' needs the case's paper_q0")
        q0 = paper_q0
    elif mode == "q" and q0 is None:
        raise ScenarioError("initial mode 'q' needs [initial].q0")
    return InitialSpec(mode=mode, q0=q0 if mode != "ik" else None)
