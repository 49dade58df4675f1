"""Turn a :class:`~cooppin.scenario.spec.Scenario` into live objects.

The objects: the arms, the payload, the grasp map, the :class:`CooperativeSystem`,
the trajectory and a consistent initial state.

Initial state (the paper's arms start at rest):

- mode ``"ik"``: the payload starts at x_od(0); each arm's q_i(0) is its IK
  solution for its grasp pose on the elbow branch the scenario names
  (``outward``: the elbow farther from the payload's centre, as in the paper's
  Case 2 vector, which this reproduces exactly);
- modes ``"paper"`` and ``"q"``: the given vector. The payload pose follows
  from arm 1's forward kinematics; every other gripper must then sit on its
  grasp within :data:`CLOSURE_TOL`, otherwise the grasp offsets do not close
  the chain and the scenario is refused. The vector is then projected onto
  the closed chain (each arm's IK seeded with it), which moves the paper's
  4-decimal vectors by about 1e-4 rad; the record keeps both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cooppin.errors import CoopPinError, KinematicsError, RobotNotFound, ScenarioError
from cooppin.model.arm import Arm, placement
from cooppin.model.robots import ERD_ROBOTS
from cooppin.model.task_space import Pose, task_space
from cooppin.resources import shipped_urdfs
from cooppin.scenario.spec import Scenario
from cooppin.sim.trajectories import Trajectory, trajectory_from_dict
from cooppin.suggest import did_you_mean
from cooppin.system.cooperative import CooperativeSystem
from cooppin.system.grasp import Grasp, GraspMap
from cooppin.system.payload import Payload

#: Largest end-effector gap [m or rad] accepted when a given q(0) should close the chain.
CLOSURE_TOL = 1e-3


@dataclass(frozen=True)
class InitialCondition:
    """A consistent start: q(0) closing the chain at x_o(0), at rest.

    Attributes:
        q0: Per-arm joint angles [rad].
        pose0: Payload pose x_o(0).
        velocity0: Payload velocity dx_o(0) (zeros).
        mode: How q0 was obtained (``"ik"``, ``"paper"``, ``"q"``).
        given_q0: The vector given in the scenario (modes ``"paper"``, ``"q"``).
        branches: Per-arm elbow branch (+1/-1) of planar 3R arms, else None.
    """

    q0: tuple[np.ndarray, ...]
    pose0: Pose
    velocity0: np.ndarray
    mode: str
    given_q0: np.ndarray | None
    branches: tuple[int | None, ...]

    @property
    def q0_stacked(self) -> np.ndarray:
        """All arms' q(0) in one vector, arm 1 first [rad]."""
        return np.concatenate(self.q0)


def _file(scenario: Scenario) -> str:
    """``"<scenario file>: "``, the prefix of every refusal (empty for a scenario built in code)."""
    return "" if scenario.source is None else f"{scenario.source}: "


def _named(exc: CoopPinError, prefix: str) -> CoopPinError:
    """``exc`` with ``prefix`` (the scenario file and key) in front of its message, its type kept."""
    msg = str(exc)
    file = prefix.split(": ", 1)[0] + ": "
    if msg.startswith(file):  # the file is named once, in front
        msg = msg[len(file):]
    exc.args = (prefix + msg,)
    return exc


def _arm_key(scenario: Scenario, k: int) -> str:
    return f"[[arms]] #{k + 1} ({scenario.arms[k].name})"


def build_arms(scenario: Scenario) -> tuple[Arm, ...]:
    """One :class:`Arm` per arm spec, placed at its base.

    Raises:
        CoopPinError: The arm's own refusal (a URDF, a frame, a DOF), naming the scenario file
            and the arm's table in front.
    """
    arms = []
    for k, spec in enumerate(scenario.arms):
        try:
            arms.append(Arm(
                spec.robot,
                ee_frame=spec.ee_frame,
                task=scenario.task,
                base=placement(spec.base_xyz, spec.base_rpy),
                name=spec.name,
                gravity=scenario.gravity,
                mass_scale=spec.link_mass_scale,
                inertia_scale=spec.link_inertia_scale,
                com_scale=spec.link_com_scale,
                root=spec.root,
                locked=dict(spec.locked),
            ))
        except CoopPinError as exc:
            if isinstance(exc, RobotNotFound):
                exc.args = (f"{exc}{robot_hint(spec.robot)}",)
            raise _named(exc, f"{_file(scenario)}{_arm_key(scenario, k)}: ") from None
    return tuple(arms)


def robot_hint(name: str) -> str:
    """``"; did you mean 'ur5'?"`` for a robot name close to a shipped or example-robot-data robot, or ``""``."""
    return did_you_mean(name, set(shipped_urdfs()) | set(ERD_ROBOTS))


def build_system(scenario: Scenario, arms: tuple[Arm, ...] | None = None) -> CooperativeSystem:
    """The closed chain of the scenario's arms, payload and grasps."""
    arms = build_arms(scenario) if arms is None else arms
    p = scenario.payload
    check_mass_ratio(scenario, arms)
    try:
        payload = Payload(mass=p.mass, inertia=p.inertia, gravity=scenario.gravity, size=p.size,
                          task=task_space(scenario.task))
    except CoopPinError as exc:
        raise _named(exc, f"{_file(scenario)}[payload]: ") from None
    grasps = []
    for k, spec in enumerate(scenario.arms):
        try:
            rotation = payload.task.grasp_rotation(spec.grasp_rpy)
        except ValueError as exc:
            raise ScenarioError(f"{_file(scenario)}{_arm_key(scenario, k)}.grasp_rpy: {exc}; "
                                f"grasp_rpy = {list(spec.grasp_rpy)}") from None
        try:
            grasps.append(Grasp(offset=spec.grasp_xyz, rotation=rotation))
        except CoopPinError as exc:
            raise _named(exc, f"{_file(scenario)}{_arm_key(scenario, k)}.grasp_xyz: ") from None
    try:
        return CooperativeSystem(arms, payload, GraspMap(grasps, payload.task))
    except CoopPinError as exc:
        raise _named(exc, f"{_file(scenario)}[[arms]] grasps: ") from None


#: Largest ratio of the payload's mass to the arms' (or of the arms' to the payload's): beyond it the
#: numbers are almost surely in the wrong unit (grams for kilograms) or a scale factor is absurd.
MAX_MASS_RATIO = 1e4


def check_mass_ratio(scenario: Scenario, arms: tuple[Arm, ...]) -> None:
    """Refuse a payload mass [kg] against the arms' links (their ``link_mass_scale`` applied) beyond 1e4 either way.

    Args:
        scenario: The scenario (its payload mass and file).
        arms: The built arms.

    Raises:
        ScenarioError: One line with both masses, the ratio, and the keys that set them.
    """
    arm_mass = float(sum(inertia.mass for arm in arms for inertia in arm.model.inertias))
    payload = float(scenario.payload.mass)
    if not (arm_mass > 0 and payload > 0):
        return  # a massless body is refused where it is read
    ratio = max(payload / arm_mass, arm_mass / payload)
    if ratio > MAX_MASS_RATIO:
        heavier = "payload" if payload > arm_mass else "arms"
        raise ScenarioError(
            f"{_file(scenario)}[payload].mass = {payload:g} kg against {arm_mass:.4g} kg of arm links "
            f"(link_mass_scale applied): the {heavier} {ratio:.3g} times heavier, beyond {MAX_MASS_RATIO:g}; "
            "kilograms expected (check payload.mass and link_mass_scale)")


def _trajectory_key(scenario: Scenario) -> str:
    return "the trajectory" if scenario.case is None else f"the trajectory of case {scenario.case}"


def build_trajectory(scenario: Scenario) -> Trajectory:
    """The desired payload trajectory x_od(t).

    Args:
        scenario: The scenario (its ``[trajectory]`` table and task).
    """
    try:
        trajectory = trajectory_from_dict(scenario.trajectory)
    except CoopPinError as exc:
        raise _named(exc, f"{_file(scenario)}[trajectory]: ") from None
    if trajectory.dim != task_space(scenario.task).dim:
        raise ScenarioError(f"{_file(scenario)}[trajectory]: {_trajectory_key(scenario)} has {trajectory.dim} "
                            f"coordinates for a {scenario.task} task")
    return trajectory


def _outward_branch(arm: Arm, target: Any, centre: np.ndarray, want: str) -> int:
    """The elbow branch whose elbow lies farther from (outward) or nearer to the payload centre."""
    scores = {}
    for branch in (1, -1):
        elbow = arm.joint_origins(arm.ik(target, branch=branch))[1]
        dist = float(np.linalg.norm(elbow[:2] - centre[:2]))
        scores[branch] = dist if want == "outward" else -dist
    return max(scores, key=scores.__getitem__)


def resolve_branches(scenario: Scenario, system: CooperativeSystem, pose0: Pose) -> tuple[int | None, ...]:
    """Per-arm elbow branch at the start (None where IK is numeric).

    Args:
        scenario: The scenario (each arm's ``elbow``).
        system: The system built from it.
        pose0: The payload's starting pose.
    """
    targets = system.grasps.gripper_poses(pose0)
    centre = system.task.position(pose0)
    out: list[int | None] = []
    for spec, arm, target in zip(scenario.arms, system.arms, targets):
        if not arm.has_closed_form_ik:
            out.append(None)
        elif spec.elbow in ("outward", "inward"):
            out.append(_outward_branch(arm, target, centre, spec.elbow))
        else:
            out.append(1 if spec.elbow == "positive" else -1)
    return tuple(out)


def _seeds(scenario: Scenario, system: CooperativeSystem) -> list[np.ndarray | None] | None:
    """Per-arm numeric-IK seeds from the scenario (None where not given), or None."""
    if all(spec.q_seed is None for spec in scenario.arms):
        return None
    out: list[np.ndarray | None] = []
    for spec, arm in zip(scenario.arms, system.arms):
        if spec.q_seed is not None and len(spec.q_seed) != arm.dof:
            raise ScenarioError(f"{_file(scenario)}[[arms]] ({spec.name}).q_seed has {len(spec.q_seed)} values; "
                                f"the arm has {arm.dof} joints")
        out.append(None if spec.q_seed is None else np.asarray(spec.q_seed, dtype=float))
    return out


def _rests(scenario: Scenario, system: CooperativeSystem) -> list[np.ndarray | None] | None:
    """Per-arm rest postures a redundant arm's start IK settles toward (None where not given), or None."""
    if all(spec.q_rest is None for spec in scenario.arms):
        return None
    for spec, arm in zip(scenario.arms, system.arms):
        if spec.q_rest is not None and len(spec.q_rest) != arm.dof:
            raise ScenarioError(f"{_file(scenario)}[[arms]] ({spec.name}).q_rest has {len(spec.q_rest)} values; "
                                f"the arm has {arm.dof} joints")
    return [None if spec.q_rest is None else np.asarray(spec.q_rest, dtype=float) for spec in scenario.arms]


def initial_condition(scenario: Scenario, system: CooperativeSystem, trajectory: Trajectory) -> InitialCondition:
    """A consistent initial state (explained at the top of ``cooppin/scenario/build.py``).

    Args:
        scenario: The scenario (its initial mode and vector, its arms' IK settings).
        system: The system built from it (the plant's, when the truth differs).
        trajectory: x_od(t): the start is x_od(0) in mode ``"ik"``.

    Raises:
        ScenarioError: If the start is unreachable, or a given q(0) does not
            close the chain with the scenario's grasp offsets.
    """
    task = system.task
    zero = np.zeros(system.n)
    mode = scenario.initial.mode
    if mode == "ik":
        x0, _, _ = trajectory.sample(0.0)
        pose0 = task.from_vector(x0)
        try:
            branches = resolve_branches(scenario, system, pose0)
            seeds = _seeds(scenario, system)
            q0 = system.joint_positions(pose0, seeds=seeds, branches=branches, rests=_rests(scenario, system))
        except KinematicsError as exc:
            msg = str(exc)
            arm = next((k for k, a in enumerate(scenario.arms) if msg.startswith(f"{a.name}:")), None)
            keys = ("[[arms]] base_xyz / grasp_xyz" if arm is None else
                    f"{_arm_key(scenario, arm)}.base_xyz / grasp_xyz")
            raise ScenarioError(f"{_file(scenario)}unreachable start: {_trajectory_key(scenario)} starts at x_od(0) = "
                                f"{np.round(x0, 4).tolist()}, which {keys} cannot reach: {msg}") from None
        except ScenarioError as exc:
            raise _named(exc, _file(scenario)) from None
        return InitialCondition(q0, pose0, zero, mode, None, branches)

    key = "[initial].q0" if mode == "q" else f"[cases.{scenario.case}].paper_q0 (--initial paper)"
    given = np.asarray(scenario.initial.q0, dtype=float)
    if given.size != system.N:
        raise ScenarioError(f"{_file(scenario)}{key} has {given.size} values; the arms have {system.N} joints in all")
    qs = system.split_joints(given)
    pose0 = system.payload_pose(qs, 0)
    gaps = system.closure_errors(qs, pose0)
    worst = float(np.max(np.abs(gaps)))
    if worst > CLOSURE_TOL:
        arm = int(np.argmax(np.max(np.abs(gaps), axis=1)))
        raise ScenarioError(
            f"{_file(scenario)}{key}: the initial q0 does not close the chain: {system.arms[arm].name}'s end "
            f"effector is {worst:.4g} (m or rad) from its grasp on the payload placed by {system.arms[0].name} "
            f"(tolerance {CLOSURE_TOL:g}); check {_arm_key(scenario, arm)}.grasp_xyz / grasp_rpy or {key}"
        )
    branches = tuple(a.elbow_branch(q) if a.has_closed_form_ik else None for a, q in zip(system.arms, qs))
    try:
        q0 = system.joint_positions(pose0, seeds=qs, branches=branches)
    except KinematicsError as exc:
        raise ScenarioError(f"{_file(scenario)}{key}: cannot project the initial q0 onto the closed chain: "
                            f"{exc}") from None
    return InitialCondition(q0, pose0, zero, mode, given, branches)
