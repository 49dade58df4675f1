"""The paper's closed chain in MuJoCo, driven by cooppin's own controller: the peer of ``cooppin bench --peer mujoco``.

:func:`mjcf` writes the MJCF of a prepared planar run from cooppin's own model
(the Pinocchio model of each :class:`~cooppin.model.arm.Arm`, so the URDF's link
lengths, masses, centres of mass and inertias, placed at the arm's base; the
payload's mass and inertia; the grasps). Each arm is a chain of bodies with one
hinge about z per joint; the payload has two slides (x, y) and a hinge (z),
like cooppin's planar payload. Each grasp is a ``weld`` equality constraint
that holds the arm's end-effector frame on its grasp frame on the payload (a
body weld between the payload and the arm's last link, with the relative pose
of the grasp and its anchor at the end effector; both frames are also sites,
for measuring the gap). Contacts are disabled; gravity is
the scenario's; joints have no limits, damping or armature.

:class:`MujocoPeer` steps that model with ``mj_step`` at a fixed time step and
calls the run's controller before every step, the same way cooppin's loop does
but on MuJoCo's state: ``q, dq`` from MuJoCo's arm joints, the payload pose and
velocity from its joints (world axes), the reference ``x_od(t)`` and the
disturbance ``tau_d(t)`` from the same run objects. ``J_e`` inside the law comes
from cooppin's kinematics on MuJoCo's ``q`` (the controller code path is
:meth:`~cooppin.control.Controller.law` unchanged). The measured grasp wrenches
are taken as ``F_e = 0``: the law's internal-force feedback ``force_gain @ F_e``
is not closed. In a rigid chain a wrench in the null space of ``J_o^T`` moves
nothing (it changes the grasp forces, not the motion), so the payload's
tracking is the same with or without it. Closing it on MuJoCo's weld forces,
which are the last step's, would be the paper's law (35) sampled, which
diverges at every rate with its K_I = 100 (docs/digital.md); cooppin solves it
with the plant at each instant instead. The torques the law applies are its
``tau_free``, plus ``tau_d(t)``, as ``qfrc_applied``. The controller's state
(the error integral) is integrated with explicit Euler at the same step.

Install the optional extra: ``pip install "cooppin[bench]"``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any, cast

import numpy as np
import pinocchio as pin

from cooppin.errors import OptionError
from cooppin.runner import PreparedRun
from cooppin.signals import Measurement

#: Time steps [s] the bench runs MuJoCo at.
DEFAULT_STEPS = (1e-4, 5e-4, 1e-3)
#: Largest tracking error [m or rad] before a run is called diverged.
DIVERGE_ERROR = 1.0

# Joint kinds of Pinocchio that map onto one MuJoCo joint: (MJCF type, axis).
_JOINTS = {
    "JointModelRX": ("hinge", (1.0, 0.0, 0.0)),
    "JointModelRY": ("hinge", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("hinge", (0.0, 0.0, 1.0)),
    "JointModelPX": ("slide", (1.0, 0.0, 0.0)),
    "JointModelPY": ("slide", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("slide", (0.0, 0.0, 1.0)),
}


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module, or a one-line error naming the extra that installs it."""
    try:
        import mujoco
    except ImportError:
        raise OptionError('the MuJoCo peer needs the optional [bench] extra: pip install "cooppin[bench]"') from None
    return cast(ModuleType, mujoco)


def _v(values: Any) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.asarray(values, dtype=float).reshape(-1))


def _pose_attrs(M: pin.SE3) -> str:
    """``pos`` and ``quat`` (w x y z) of a placement, as MJCF attributes."""
    x, y, z, w = pin.Quaternion(M.rotation).coeffs()
    return f'pos="{_v(M.translation)}" quat="{_v((w, x, y, z))}"'


def _name(text: str) -> str:
    return text.replace(":", "_")


def _joint_kind(model: pin.Model, j: int, where: str) -> tuple[str, tuple[float, ...]]:
    joint = model.joints[j]
    kind = joint.shortname()
    if kind in _JOINTS:
        return _JOINTS[kind]
    if kind == "JointModelRevoluteUnaligned":
        return "hinge", tuple(float(a) for a in joint.extract().axis)
    if kind == "JointModelPrismaticUnaligned":
        return "slide", tuple(float(a) for a in joint.extract().axis)
    raise OptionError(f"{where}: joint {model.names[j]} is a {kind}; the MuJoCo peer maps one-axis joints only")


def _arm_xml(arm: Any, site: str, indent: str) -> tuple[list[str], str, pin.SE3]:
    """The arm's bodies, nested, one per joint of its (placed) Pinocchio model, and its end-effector site.

    Returns:
        The MJCF lines, the last body's name, and the end-effector frame in that body's frame.
    """
    model = arm.model
    lines = []
    depth = 0
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            raise OptionError(f"{arm.name}: the MuJoCo peer maps serial chains only")
        kind, axis = _joint_kind(model, j, arm.name)
        inertia = model.inertias[j]
        I = inertia.inertia  # noqa: E741 - about the centre of mass, joint axes
        pad = indent + "  " * depth
        body = f"{_name(model.names[j])}_body"
        lines.append(f'{pad}<body name="{body}" {_pose_attrs(model.jointPlacements[j])}>')
        lines.append(f'{pad}  <joint name="{_name(model.names[j])}" type="{kind}" axis="{_v(axis)}"/>')
        full = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        lines.append(f'{pad}  <inertial pos="{_v(inertia.lever)}" mass="{inertia.mass:.17g}" '
                     f'fullinertia="{_v(full)}"/>')
        depth += 1
    frame = model.frames[arm.ee_frame_id]
    if frame.parentJoint != model.njoints - 1:
        raise OptionError(f"{arm.name}: the end-effector frame is not on the last joint")
    lines.append(f'{indent + "  " * depth}<site name="{site}" {_pose_attrs(frame.placement)}/>')
    for d in range(depth - 1, -1, -1):
        lines.append(f"{indent}{'  ' * d}</body>")
    return lines, body, pin.SE3(frame.placement)


def mjcf(run: PreparedRun, dt: float = 1e-4, integrator: str = "Euler", solref: tuple[float, float] | None = None,
         solimp: tuple[float, ...] | None = None) -> str:
    """The MJCF of the run's plant (its arms, payload and grasps; explained at the top of ``cooppin/peers/mujoco.py``).

    Args:
        run: A prepared planar run (the plant's system is the one written).
        dt: MuJoCo's time step [s].
        integrator: MuJoCo's ``option/integrator`` (``Euler``, ``implicitfast``, ``RK4``, ...).
        solref: The welds' ``solref`` (None: MuJoCo's default).
        solimp: The welds' ``solimp`` (None: MuJoCo's default).

    Raises:
        OptionError: A spatial scenario, or a joint the peer cannot map.
    """
    system = run.system
    if system.task.name != "planar":
        raise OptionError(f"the MuJoCo peer builds planar scenarios; this one is {system.task.name}")
    if not (math.isfinite(dt) and dt > 0):
        raise OptionError(f"MuJoCo time step must be > 0 s, got {dt}")
    gravity = system.arms[0].gravity_vector
    izz = float(np.asarray(system.payload.inertia, dtype=float).reshape(-1)[-1])
    lines = [f'<mujoco model="cooppin_{_name(run.scenario.name)}">',
             '  <compiler angle="radian" autolimits="true"/>',
             f'  <option timestep="{dt:.17g}" gravity="{_v(gravity)}" integrator="{integrator}">',
             '    <flag contact="disable"/>',
             "  </option>",
             "  <worldbody>"]
    tips = []
    for arm in system.arms:
        arm_lines, last_body, ee = _arm_xml(arm, f"{_name(arm.name)}_ee", "    ")
        lines += arm_lines
        tips.append((last_body, ee))
    payload_lines, grasps = _payload_xml(run, izz)
    lines += payload_lines
    lines += _welds(tips, grasps, solref, solimp)
    lines += ["  </equality>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def _payload_xml(run: PreparedRun, izz: float) -> tuple[list[str], list[pin.SE3]]:
    """The payload's body (two slides and a hinge, like cooppin's planar payload) and its grasp frames.

    Its frame is its centre of mass. Only izz enters the planar motion; ixx = iyy = izz keeps the
    inertia physical.
    """
    system = run.system
    q0 = run.initial.q0
    grasps: list[pin.SE3] = []
    lines = ['    <body name="payload" pos="0 0 0">',
             '      <joint name="payload_x" type="slide" axis="1 0 0"/>',
             '      <joint name="payload_y" type="slide" axis="0 1 0"/>',
             '      <joint name="payload_theta" type="hinge" axis="0 0 1"/>',
             f'      <inertial pos="0 0 0" mass="{system.payload.mass:.17g}" diaginertia="{_v((izz, izz, izz))}"/>']
    for k, (arm, grasp) in enumerate(zip(system.arms, system.grasps.grasps)):
        offset = np.zeros(3)
        given = np.asarray(grasp.offset, dtype=float).reshape(-1)
        offset[: given.size] = given
        offset[2] = arm.placement_of_ee(q0[k]).translation[2]  # the arm's plane (a planar grasp ignores z)
        angle = float(np.asarray(grasp.rotation, dtype=float).reshape(-1)[-1])
        grasps.append(pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, angle), offset))
        lines.append(f'      <site name="payload_grasp{k + 1}" {_pose_attrs(grasps[-1])}/>')
    lines += ["    </body>", "  </worldbody>", "  <equality>"]
    return lines, grasps


def _welds(tips: list[tuple[str, pin.SE3]], grasps: list[pin.SE3], solref: tuple[float, float] | None,
           solimp: Any) -> list[str]:
    """A weld per grasp: each arm's last link held to its grasp frame on the payload."""
    extra = "" if solref is None else f' solref="{_v(solref)}"'
    extra += "" if solimp is None else f' solimp="{_v(solimp)}"'
    lines = []
    for k, ((last_body, ee), grasp_site) in enumerate(zip(tips, grasps)):
        # The anchor, the end effector in body2's (the arm's last link's) frame, is held at relpose's
        # position in body1's (the payload's) frame, the grasp point; relpose's quaternion is body2's
        # orientation in body1's, that of the grasp frame less the end effector's in its link. (Body welds:
        # site welds need a newer MuJoCo than the extra's lower bound.) The test checks the start is closed.
        x, y, z, w = pin.Quaternion(grasp_site.rotation @ ee.rotation.T).coeffs()
        lines.append(f'    <weld name="grasp{k + 1}" body1="payload" body2="{last_body}" '
                     f'anchor="{_v(ee.translation)}" '
                     f'relpose="{_v((*grasp_site.translation, w, x, y, z))}"{extra}/>')
    return lines


@dataclass(frozen=True)
class PeerResult:
    """One MuJoCo run.

    Attributes:
        dt: Time step [s].
        duration: Simulated time [s] (up to the stop, if it stopped).
        steps: ``mj_step`` calls (each with one controller call).
        wall_s: Wall time of the stepping loop [s] (the model is built before).
        physics_s: The part of it spent in ``mj_step`` [s] (the rest: the controller and the loop).
        t: Logged times [s].
        e: Tracking errors e_o = x_od - x_o at the logged times (samples x n) [m, m, rad].
        gap_position: Largest distance between an end-effector site and its grasp site [m].
        gap_angle: Largest angle between their frames [rad].
        ok: False when the run stopped (non-finite state or |e| above :data:`DIVERGE_ERROR`).
        message: Why it stopped (empty when ok).
    """

    dt: float
    duration: float
    steps: int
    wall_s: float
    physics_s: float
    t: np.ndarray
    e: np.ndarray
    gap_position: float
    gap_angle: float
    ok: bool
    message: str

    @property
    def max_error(self) -> float:
        """The largest |e_o| over the logged samples and coordinates [m or rad]."""
        return float(np.max(np.abs(self.e))) if self.e.size else float("nan")

    @property
    def us_per_step(self) -> float:
        """Wall time per step, controller call included [us]."""
        return 1e6 * self.wall_s / max(self.steps, 1)


class MujocoPeer:
    """The run's plant in MuJoCo with weld constraints, driven by the run's controller.

    Explained at the top of ``cooppin/peers/mujoco.py``.

    Args:
        run: A prepared planar run; its controller, trajectory, disturbance and start are used.
        dt: Time step [s].
        integrator: MuJoCo's integrator (default ``Euler``, MuJoCo's own default).
        solref: The welds' ``solref`` (None: MuJoCo's default).
        solimp: The welds' ``solimp`` (None: MuJoCo's default).
    """

    def __init__(self, run: PreparedRun, dt: float = 1e-4, integrator: str = "Euler",
                 solref: tuple[float, float] | None = None, solimp: tuple[float, ...] | None = None):
        self.mujoco = import_mujoco()
        self.run = run
        self.dt = float(dt)
        self.xml = mjcf(run, self.dt, integrator, solref, solimp)
        mj = self.mujoco
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        names = [_name(n) for arm in run.system.arms for n in arm.joint_names]
        joints = [self.model.joint(n).id for n in names]
        self._arm_q = np.array([self.model.jnt_qposadr[j] for j in joints])
        self._arm_v = np.array([self.model.jnt_dofadr[j] for j in joints])
        payload = [self.model.joint(n).id for n in ("payload_x", "payload_y", "payload_theta")]
        self._pay_q = np.array([self.model.jnt_qposadr[j] for j in payload])
        self._pay_v = np.array([self.model.jnt_dofadr[j] for j in payload])
        self._sites = [(self.model.site(f"{_name(a.name)}_ee").id, self.model.site(f"payload_grasp{k + 1}").id)
                       for k, a in enumerate(run.system.arms)]

    def reset(self) -> None:
        """MuJoCo's state at cooppin's start: q(0) closing the chain at x_o(0), at rest; the controller reset."""
        mj, d = self.mujoco, self.data
        mj.mj_resetData(self.model, d)
        d.qpos[self._arm_q] = self.run.initial.q0_stacked
        d.qpos[self._pay_q] = self.run.system.task.to_vector(self.run.initial.pose0)
        mj.mj_forward(self.model, d)
        self.run.controller.reset()

    def closure_gaps(self) -> tuple[float, float]:
        """Largest (distance [m], angle [rad]) between an end-effector site and its grasp site, now."""
        self.mujoco.mj_kinematics(self.model, self.data)
        d = self.data
        dist = angle = 0.0
        for ee, grasp in self._sites:
            dist = max(dist, float(np.linalg.norm(d.site_xpos[ee] - d.site_xpos[grasp])))
            R = d.site_xmat[ee].reshape(3, 3).T @ d.site_xmat[grasp].reshape(3, 3)
            angle = max(angle, float(np.linalg.norm(pin.log3(R))))
        return dist, angle

    def measure(self) -> Measurement:
        """What the controller sees: q, dq of the arms and x_o, dx_o of the payload, from MuJoCo's state."""
        d = self.data
        return Measurement(d.qpos[self._arm_q], d.qvel[self._arm_v], d.qpos[self._pay_q], d.qvel[self._pay_v])

    def simulate(self, duration: float, log_rate: float = 200.0) -> PeerResult:
        """Step ``duration`` seconds from :meth:`reset`, the controller called before every ``mj_step``.

        Errors and weld gaps are logged every ``1 / log_rate`` seconds (the step rounded).
        """
        if not (math.isfinite(duration) and duration > 0):
            raise OptionError(f"duration must be > 0 s, got {duration}")
        self.reset()
        m, d, dt = self.model, self.data, self.dt
        run = self.run
        ctrl, reference, disturbance, task = run.controller, run.simulation.reference, run.disturbance, run.system.task
        z = np.array(ctrl.initial_state(), dtype=float)
        no_force = np.zeros(run.system.m * run.system.n)
        steps = int(round(duration / dt))
        every = max(1, int(round(1.0 / (log_rate * dt))))
        arm_q, arm_v, pay_q, pay_v = (_index(a) for a in (self._arm_q, self._arm_v, self._pay_q, self._pay_v))
        qpos, qvel, qfrc = d.qpos, d.qvel, d.qfrc_applied
        step, clock = self.mujoco.mj_step, time.perf_counter
        ts: list[float] = []
        es: list[np.ndarray] = []
        gap_p = gap_a = physics = 0.0
        ok, message, done = True, "", 0
        start = clock()
        for k in range(steps):
            t = k * dt
            meas = Measurement(qpos[arm_q].copy(), qvel[arm_v].copy(), qpos[pay_q].copy(), qvel[pay_v].copy())
            ref = reference(t)
            law = ctrl.torque_law(meas, ref, z)
            rate = law.state_rate if law.state_rate is not None else ctrl.state_derivative(meas, ref, z, no_force)
            qfrc[arm_v] = law.tau_free + disturbance(t)
            if k % every == 0:
                e = task.difference(ref.x, meas.pose)
                ts.append(t)
                es.append(e)
                p, a = self.closure_gaps()
                gap_p, gap_a = max(gap_p, p), max(gap_a, a)
                if not (np.all(np.isfinite(e)) and float(np.max(np.abs(e))) <= DIVERGE_ERROR):
                    ok, message = False, f"diverged at t = {t:.4g} s (|e| > {DIVERGE_ERROR:g} or not finite)"
                    break
            tick = clock()
            step(m, d)
            physics += clock() - tick
            z = z + dt * rate
            done = k + 1
        wall = clock() - start
        if ok and not np.all(np.isfinite(qpos)):
            ok, message = False, "non-finite state"
        return PeerResult(self.dt, done * dt, done, wall, physics, np.array(ts), np.array(es), gap_p, gap_a, ok,
                          message)


def _index(addresses: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive addresses (a cheaper read than fancy indexing), else the addresses."""
    a = np.asarray(addresses)
    if a.size and np.array_equal(a, np.arange(a[0], a[0] + a.size)):
        return slice(int(a[0]), int(a[0]) + a.size)
    return a


@dataclass(frozen=True)
class Agreement:
    """MuJoCo's run against cooppin's, same scenario, controller and gains.

    Attributes:
        cooppin_max_error, mujoco_max_error: max |e_o| over the run [m or rad].
        max_difference: Largest |e_cooppin(t) - e_mujoco(t)| at the common logged times [m or rad].
        gap_position, gap_angle: MuJoCo's largest weld gaps [m, rad].
        cooppin_gap: cooppin's largest position closure violation [m].
    """

    cooppin_max_error: float
    mujoco_max_error: float
    max_difference: float
    gap_position: float
    gap_angle: float
    cooppin_gap: float

    @property
    def relative_difference(self) -> float:
        """|max |e| of MuJoCo - of cooppin| / max |e| of cooppin."""
        return abs(self.mujoco_max_error - self.cooppin_max_error) / self.cooppin_max_error


def agreement(run: PreparedRun, duration: float = 1.0, dt: float = 1e-4, log_rate: float = 200.0) -> Agreement:
    """Run ``run`` for ``duration`` seconds in cooppin and in MuJoCo at ``dt``, and compare the tracking errors.

    Args:
        run: The prepared run.
        duration: Simulated time [s].
        dt: MuJoCo's time step [s].
        log_rate: Samples per second of both runs [Hz].
    """
    import dataclasses

    mine = dataclasses.replace(run, duration=float(duration), log_rate=float(log_rate))
    result = mine.run(progress=False)
    peer = MujocoPeer(run, dt).simulate(duration, log_rate)
    e_c = np.asarray(result.data["e"], dtype=float)
    e_m = peer.e
    diffs = [np.max(np.abs(np.interp(peer.t, result.t, e_c[:, i]) - e_m[:, i])) for i in range(e_c.shape[1])]
    return Agreement(float(np.max(np.abs(e_c))), peer.max_error, float(max(diffs)), peer.gap_position,
                     peer.gap_angle, float(result.max_closure_position))
