"""Scenario values: validated, frozen dataclasses (built by :mod:`.load`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

#: IK branch choices for an arm's starting configuration.
ELBOW_CHOICES = ("outward", "inward", "positive", "negative")
#: How the initial joint angles are obtained.
INITIAL_MODES = ("ik", "paper", "q")


@dataclass(frozen=True)
class ArmSpec:
    """One arm of a scenario.

    Attributes:
        name: Unique name (prefix of its joints and frames).
        robot: URDF path, shipped URDF name or example-robot-data robot.
        ee_frame: End-effector frame (None: the robot's default).
        base_xyz, base_rpy: Placement of the URDF root in the world [m, rad].
        grasp_xyz, grasp_rpy: End-effector frame in the payload frame [m, rad].
        elbow: Starting IK branch of a planar 3R (see :data:`ELBOW_CHOICES`).
        q_seed: Starting guess [rad] for numeric IK (arms without closed-form
            IK, e.g. a UR5): it picks the branch the run starts on.
    """

    name: str
    robot: str
    ee_frame: str | None
    base_xyz: tuple[float, float, float]
    base_rpy: tuple[float, float, float]
    grasp_xyz: tuple[float, float, float]
    grasp_rpy: tuple[float, float, float]
    elbow: str | None = "outward"
    q_seed: tuple[float, ...] | None = None


@dataclass(frozen=True)
class PayloadSpec:
    """The payload: mass [kg], inertia [kg m^2] and drawn box size [m]."""

    mass: float
    inertia: object
    size: tuple[float, float, float]


@dataclass(frozen=True)
class InitialSpec:
    """How the initial state is set.

    Attributes:
        mode: ``"ik"`` (from x_od(0)), ``"paper"`` (the case's ``paper_q0``) or
            ``"q"`` (the vector ``q0``).
        q0: Stacked joint angles [rad] for mode ``"q"`` (or the paper's vector).
    """

    mode: str = "ik"
    q0: tuple[float, ...] | None = None


#: Plants, controllers by name.
PLANTS = ("full", "reduced")
CONTROLLERS = ("pid", "npid", "cnn")


@dataclass(frozen=True)
class SimulationSpec:
    """How long and with what: duration [s], plant, controller, log rate [Hz]."""

    duration: float = 6.0
    plant: str = "full"
    controller: str = "npid"
    log_rate: float = 200.0


@dataclass(frozen=True)
class Scenario:
    """A fully resolved scenario: system, trajectory and initial state.

    Attributes:
        name: Scenario name.
        source: The file it was read from (None if built in code).
        task: ``"planar"`` or ``"spatial"``.
        gravity: Gravity vector [m/s^2].
        payload: The payload.
        arms: The arms, in order.
        case: The selected case (None for scenarios without cases).
        trajectory: Desired trajectory table (``kind`` plus parameters).
        initial: How the initial state is set.
        paper_q0: The paper's literal initial vector for this case, if any.
        simulation: Duration, plant, controller and log rate.
        integrator: Integrator table (method, rtol, atol, step), {} for the default.
        disturbance: Disturbance table (kind plus parameters).
        controllers: Per-controller gain tables (name -> parameters).
        F_Id: Desired internal wrenches (mn), None for zeros.
    """

    name: str
    source: Path | None
    task: str
    gravity: tuple[float, float, float]
    payload: PayloadSpec
    arms: tuple[ArmSpec, ...]
    case: str | None
    trajectory: dict
    initial: InitialSpec = field(default_factory=InitialSpec)
    paper_q0: tuple[float, ...] | None = None
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    integrator: dict = field(default_factory=dict)
    disturbance: dict = field(default_factory=lambda: {"kind": "paper"})
    controllers: dict = field(default_factory=dict)
    F_Id: tuple[float, ...] | None = None

    def to_dict(self) -> dict:
        """JSON-ready form (for run records)."""
        out = asdict(self)
        out["source"] = None if self.source is None else str(self.source)
        return out
