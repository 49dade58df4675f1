"""The parts of a scenario: validated, frozen dataclasses of its arms, payload, start and run settings.

:mod:`.readers` builds them from a scenario file's tables; :class:`~cooppin.scenario.spec.Scenario` holds them.
"""

from __future__ import annotations

from dataclasses import dataclass

from cooppin.plants import DEFAULT_PLANT
from cooppin.system.closed_chain import PROXIMAL_MU

#: IK branch choices for an arm's starting configuration.
ELBOW_CHOICES = ("outward", "inward", "positive", "negative")
#: What a scenario's truth may change: the physical system, not the controllers or the run.
TRUTH_PREFIXES = ("payload.", "arms.", "scenario.gravity")
#: Default null-space posture gains of a redundant arm: null_kp [N m/rad], null_kd [N m s/rad].
NULL_KP, NULL_KD = 25.0, 10.0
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
        link_mass_scale, link_inertia_scale, link_com_scale: Factors on every
            link's mass, rotational inertia about its centre of mass, and
            centre-of-mass position in its joint frame (1: the URDF's values).
        root: The link the arm's chain starts at (None: the URDF's root). The
            joints above it and off the chain (a torso, a head, the other arm)
            are locked at ``locked`` (their neutral value otherwise); ``base_xyz``
            / ``base_rpy`` place the URDF's root, so two arms of one robot share them.
        locked: Joint name -> position [rad or m] of the locked joints off the chain.
        q_rest: Rest posture of a redundant arm [rad] for its null-space term (None: q(0)).
        null_kp, null_kd: Gains of that term, [N m/rad] and [N m s/rad] (0 and 0: none).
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
    link_mass_scale: float = 1.0
    link_inertia_scale: float = 1.0
    link_com_scale: float = 1.0
    root: str | None = None
    locked: tuple[tuple[str, float], ...] = ()
    q_rest: tuple[float, ...] | None = None
    null_kp: float = NULL_KP
    null_kd: float = NULL_KD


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


@dataclass(frozen=True)
class SimulationSpec:
    """How long and with what: duration [s], plant, controller, log rate [Hz].

    ``proximal_mu`` is the damping of the Pinocchio plant's constraint solver (in (0, 1e-6]).
    """

    duration: float = 6.0
    plant: str = DEFAULT_PLANT
    controller: str = "npid"
    log_rate: float = 200.0
    proximal_mu: float = PROXIMAL_MU
