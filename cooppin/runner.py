"""One run, end to end: scenario -> system, plant, controller -> simulation -> run record.

This is the public run path (``cooppin.prepare``, ``cooppin.simulate``) that
``cooppin simulate``, the paper reproduction, the sweeps and ``check-gains``
all use; it only assembles the layers below it.

A scenario describes the *nominal* system, which the controllers know. Its
``[truth]`` table (and :attr:`RunOptions.truth`) says where the plant differs:
the plant simulates the scenario with those dotted keys applied, its initial
state closes the plant's chain, and the run record states both.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import platform
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from cooppin.control.base import Controller
from cooppin.control.guard import is_user_class, plugin_error, source_site
from cooppin.control.kinematics import Kinematics
from cooppin.control.null_space import NullSpacePosture
from cooppin.control.registry import controller_class
from cooppin.errors import CoopPinError, OptionError, ScenarioError
from cooppin.model.task_space import task_space
from cooppin.plants import PLANTS, JointSpacePlant, PinocchioPlant, Plant
from cooppin.record.metrics import performance_indices
from cooppin.record.record import check_record_target, record_lock, write_record
from cooppin.scenario import (
    InitialCondition,
    Scenario,
    apply_overrides,
    build_system,
    build_trajectory,
    initial_condition,
    load_scenario,
)
from cooppin.sim import integrators as _integrators
from cooppin.sim.digital import DigitalControl
from cooppin.sim.disturbances import Disturbance, disturbance_from_dict
from cooppin.sim.integrators import DEFAULT, IntegratorSpec
from cooppin.sim.loop import RunResult, Simulation
from cooppin.sim.trajectories import Trajectory
from cooppin.suggest import did_you_mean
from cooppin.system.cooperative import CooperativeSystem

#: Folder of a run record that holds copies of the URDFs the run used.
URDF_DIR = "urdf"
#: Largest memory [bytes] a run may ask for up front: the log buffers (duration x log rate
#: samples of 7n + 5N + 3mn float64 each) and an implicit integrator's Jacobian. The run is
#: refused, before anything is allocated, above this or above the memory available now.
MAX_RUN_BYTES = 2 * 1024**3
#: Smallest relative tolerance an adaptive integrator can meet (100 x machine epsilon; scipy
#: raises smaller ones to this with a warning).
MIN_RTOL = 100 * float(np.finfo(float).eps)
#: Largest relative tolerance accepted.
MAX_RTOL = 1.0
#: Smallest absolute tolerance accepted (states in metres and radians: round-off below it).
MIN_ATOL = 1e-14


@dataclass(frozen=True)
class RunOptions:
    """What a user may change for one run (None: the scenario's value).

    Attributes:
        scenario: A :class:`~cooppin.scenario.Scenario`, a scenario file, or a
            shipped name (default ``"paper"``).
        case: Case of the scenario.
        initial: Initial-state mode override (``ik``, ``paper``, ``q``).
        controller: A controller name, ``file.py:Class``, ``module:Class`` or
            class (see :func:`~cooppin.control.registry.controller_class`).
        plant: ``"pinocchio"``, ``"full"``, ``"reduced"`` (see :data:`~cooppin.plants.PLANTS`) or a
            :class:`~cooppin.plants.Plant` subclass; None: the scenario's.
        duration: Simulated time [s].
        integrator: Method override; ``rtol``, ``atol``, ``step`` its settings.
        urdf: Replace every arm's robot with this URDF (its only tip is the end effector).
        log_rate: Samples per second [Hz].
        overrides: Dotted keys into the scenario (``"payload.mass"``,
            ``"controllers.npid.k1"``) set for the controllers and the plant alike.
        truth: Dotted keys into ``payload`` and ``arms`` set for the plant only,
            on top of the scenario's own ``[truth]``.
    """

    scenario: str | Path | Scenario = "paper"
    case: str | None = None
    initial: str | None = None
    controller: str | type[Controller] | None = None
    plant: str | type[Plant] | None = None
    duration: float | None = None
    integrator: str | None = None
    rtol: float | None = None
    atol: float | None = None
    step: float | None = None
    urdf: str | None = None
    log_rate: float | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    truth: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PreparedRun:
    """Everything a run needs, built and checked, before simulating.

    Attributes:
        scenario: The resolved (nominal) scenario, with its ``truth``.
        nominal: The nominal system the controller knows.
        plant: The plant (``plant.system`` is the truth it simulates).
        controller: The controller.
        trajectory, disturbance, initial: x_od(t), tau_d(t) and the start.
        integrator, duration, log_rate: How the run is integrated and logged.
        options: The options it was prepared from.
        digital: How the controller is implemented (the scenario's ``[control]`` table).

    Swap the controller or the plant with :meth:`replace`; never by assignment.
    """

    scenario: Scenario
    nominal: CooperativeSystem
    plant: Plant
    controller: Controller
    trajectory: Trajectory
    disturbance: Disturbance
    initial: InitialCondition
    integrator: IntegratorSpec
    duration: float
    log_rate: float
    options: RunOptions = RunOptions()
    digital: DigitalControl = DigitalControl()

    @property
    def system(self) -> CooperativeSystem:
        """The system the plant simulates (the truth)."""
        return self.plant.system

    @cached_property
    def simulation(self) -> Simulation:
        """The simulation loop of this plant and controller."""
        F_Id = None if self.scenario.F_Id is None else np.asarray(self.scenario.F_Id)
        return Simulation(self.plant, self.controller, self.trajectory, self.disturbance, F_Id=F_Id,
                          digital=self.digital)

    def replace(self, controller: str | type[Controller] | Controller | None = None,
                plant: str | type[Plant] | Plant | None = None, **changes) -> PreparedRun:
        """A copy with another controller and/or plant (names, classes or built objects), or other fields.

        A controller given by name or class is built on this run's nominal
        model with the scenario's gain table; the integrator is chosen again for
        it unless the options fixed it.
        """
        if plant is not None:
            changes["plant"] = plant if isinstance(plant, Plant) else make_plant(
                plant, self.system, self.scenario.simulation.proximal_mu)
        if controller is not None:
            if not isinstance(controller, Controller):
                controller = _build_controller(controller, self.scenario, self.nominal)
            if controller.null_space is None:
                controller.null_space = null_space_term(self.scenario, self.nominal, self.initial)
            changes["controller"] = controller
            if "integrator" not in changes:
                changes["integrator"] = _integrator(self.scenario, self.options, controller)
        return dataclasses.replace(self, **changes)

    def run(self, progress: bool | None = None, on_logged=None) -> RunResult:
        """Simulate (see :meth:`~cooppin.sim.loop.Simulation.run`, also for ``on_logged``)."""
        return self.simulation.run(self.initial, self.duration, self.integrator, self.log_rate, progress=progress,
                                   on_logged=on_logged)

    def summary(self, result: RunResult) -> dict:
        """The ``summary.json`` of a run of this preparation (see :func:`summary`)."""
        return summary(self, result)


def make_plant(spec: str | type[Plant], system: CooperativeSystem, proximal_mu: float | None = None) -> Plant:
    """The plant ``"pinocchio"``, ``"full"``, ``"reduced"`` (see :data:`~cooppin.plants.PLANTS`) or of a given class.

    ``proximal_mu`` sets the Pinocchio plant's solver damping (None: its default).
    """
    if isinstance(spec, type) and issubclass(spec, Plant):
        cls = spec
    elif spec in PLANTS:
        cls = PLANTS[spec]
    else:
        raise OptionError(f"unknown plant {spec!r}; choose one of: {', '.join(PLANTS)}{did_you_mean(spec, PLANTS)}")
    if proximal_mu is not None and issubclass(cls, PinocchioPlant):
        return cls(system, mu=proximal_mu)
    return cls(system)


def null_space_term(scenario: Scenario, nominal: CooperativeSystem, initial) -> NullSpacePosture | None:
    """The redundant arms' null-space posture term: the scenario's ``null_kp``, ``null_kd``, ``q_rest`` (else q(0)).

    None when no arm is redundant.
    """
    if not nominal.redundant:
        return None
    rests = [np.asarray(spec.q_rest if spec.q_rest is not None else q0, dtype=float)
             for spec, q0 in zip(scenario.arms, initial.q0)]
    for spec, arm, rest in zip(scenario.arms, nominal.arms, rests):
        if rest.size != arm.dof:
            raise ScenarioError(f"{_where(scenario)}[[arms]] ({spec.name}).q_rest has {rest.size} values; "
                                f"the arm has {arm.dof} joints")
    return NullSpacePosture(nominal, rests, [s.null_kp for s in scenario.arms], [s.null_kd for s in scenario.arms])


def _integrator(scenario: Scenario, opts: RunOptions, controller: Controller) -> IntegratorSpec:
    """The scenario's integrator, else the controller's preferred one, with command-line overrides."""
    table = dict(controller.preferred_integrator or {})
    table.update(scenario.integrator)
    for key in ("rtol", "atol", "step"):
        value = getattr(opts, key)
        if value is not None:
            table[key] = value
    if opts.integrator is not None:
        table["method"] = opts.integrator
    fields = {f.name: getattr(DEFAULT, f.name) for f in dataclasses.fields(IntegratorSpec)}
    fields.update(table)
    try:
        return IntegratorSpec(method=str(fields["method"]), rtol=float(fields["rtol"]), atol=float(fields["atol"]),
                              step=float(fields["step"]))
    except (TypeError, ValueError) as exc:
        raise OptionError(f"bad integrator setting: {exc}") from None


#: What a controller raises for a gain table it refuses; a user's controller (one not in cooppin)
#: may also raise Python's own types, which are reported the same way (in cooppin's they are bugs).
_GAIN_ERRORS = (OptionError, ScenarioError)
_USER_GAIN_ERRORS = (OptionError, ScenarioError, TypeError, ValueError, ArithmeticError)


def _build_controller(spec, scenario: Scenario, nominal: CooperativeSystem, from_scenario: bool = False,
                      overridden: tuple[str, ...] = ()) -> Controller:
    try:
        cls = controller_class(spec)
    except OptionError as exc:
        if from_scenario and scenario.source is not None:  # the scenario named it: say where
            exc.args = (f"{scenario.source}: [simulation].controller: {exc}",)
        raise exc from None
    name = scenario.gain_table(spec, cls.label())
    table = scenario.controllers.get(name)
    kin = Kinematics(nominal)
    refused = _GAIN_ERRORS if cls.__module__.startswith("cooppin.") else _USER_GAIN_ERRORS
    try:
        return cls.from_parameters(kin, table, model=nominal)
    except refused as exc:
        raise _gain_error(cls, kin, nominal, table, name, scenario, exc, overridden) from None
    except MemoryError:
        raise OptionError(f"{_where(scenario)}[controllers.{name}]: the controller's parameters ask for more "
                          "memory than this machine has") from None
    except Exception as exc:
        if not is_user_class(cls) or isinstance(exc, CoopPinError):
            raise  # a bug in cooppin's own controller (its whole traceback), or an error already one line
        raise plugin_error(f"controller {cls.__name__}: its __init__ ({source_site(cls.__init__)})", exc, cls) from None


def _where(scenario: Scenario) -> str:
    return "" if scenario.source is None else f"{scenario.source}: "


def _gain_error(cls, kin, nominal, table, name: str, scenario: Scenario, exc: Exception,
                overridden: tuple[str, ...] = ()) -> CoopPinError:
    """``exc`` (a refused gain table) as one line naming the scenario file and ``[controllers.NAME].key``.

    The key is found by building the controller with each key of the table alone.
    """
    where = _where(scenario)
    message = str(exc) if isinstance(exc, CoopPinError) else f"{type(exc).__name__}: {exc}"
    kind = OptionError if type(exc) is OptionError else ScenarioError
    blamed = [k for k in overridden if k.startswith(f"controllers.{name}.")]
    if message.startswith("[controllers."):  # unknown keys: the table is already named
        return kind(f"{'override: ' if blamed else where}{message}")
    culprit = None
    if table:
        try:
            cls.from_parameters(kin, {}, model=nominal)
            defaults_build = True
        except Exception:  # noqa: BLE001 - the defaults fail too: no single key is to blame
            defaults_build = False
        if defaults_build:
            for key, value in table.items():
                try:
                    cls.from_parameters(kin, {key: value}, model=nominal)
                except Exception:  # noqa: BLE001 - this key alone is refused
                    culprit = key
                    break
    at = f"[controllers.{name}].{culprit}" if culprit is not None else f"[controllers.{name}]"
    if f"controllers.{name}.{culprit}" in overridden:
        where = "override: "  # the override set the refused value, not the scenario file
    return kind(f"{where}{at}: {message}")


def _samples(duration: float, log_rate: float) -> float:
    product = duration * log_rate
    return math.floor(product + 1e-9) + 1 if math.isfinite(product) else math.inf


def available_memory() -> int | None:
    """Memory [bytes] available to a new allocation now (Linux ``MemAvailable``), None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _memory_cap() -> tuple[int, str]:
    avail = available_memory()
    if avail is not None and avail < MAX_RUN_BYTES:
        return avail, "the memory available now"
    return MAX_RUN_BYTES, f"the {MAX_RUN_BYTES / 1024**3:g} GiB cooppin allows a run"


def check_log_size(scenario: Scenario, duration: float, log_rate: float) -> None:
    """Refuse a run whose log buffers would not fit, before anything is allocated.

    The loop allocates ``duration x log_rate + 1`` rows of ``7n + 5N + 3mn`` float64 up front
    (n task coordinates, N = m n joints for m non-redundant arms).
    """
    n = task_space(scenario.task).dim
    m = len(scenario.arms)
    width = 7 * n + 5 * m * n + 3 * m * n
    samples = _samples(duration, log_rate)
    need = samples * width * 8.0
    cap, what = _memory_cap()
    if not need <= cap:
        largest = max(1, int(cap // (width * 8)) - 1)
        raise OptionError(
            f"duration {duration:g} s at log rate {log_rate:g} Hz logs {samples:.4g} samples of {width} values "
            f"({need / 1024**3:.3g} GiB), more than {what}; log at most {largest} samples "
            "(shorter --duration or lower --log-rate)")


def check_integrator(spec: IntegratorSpec, state_dim: int) -> None:
    """Refuse integrator settings that cannot work.

    It refuses a tolerance no method meets, a step that would trip the runaway guard at once, or an
    implicit method's Jacobian that would not fit in memory.

    Args:
        spec: The integrator settings.
        state_dim: Dimension of the integrated state.

    Raises:
        OptionError: For settings that cannot work (one line).
    """
    if spec.method != "rk4":
        if not MIN_RTOL <= spec.rtol <= MAX_RTOL:
            raise OptionError(f"integrator rtol = {spec.rtol:g} is outside [{MIN_RTOL:.3g}, {MAX_RTOL:g}] "
                              "(100 x machine epsilon is the smallest an integrator can meet)")
        if spec.atol < MIN_ATOL:
            raise OptionError(f"integrator atol = {spec.atol:g} is below {MIN_ATOL:g} (round-off of states in "
                              "metres and radians)")
    guard = _integrators.MAX_EVALUATIONS_PER_SECOND
    if spec.step > 0:
        per_second = (4.0 if spec.method == "rk4" else 1.0) / spec.step
        if per_second > guard:
            raise OptionError(f"integrator step {spec.step:g} s needs {per_second:.3g} evaluations per simulated "
                              f"second, more than the {guard} the runaway guard allows")
    dense = spec.method != "cvode" or state_dim <= _integrators.CVODE_DENSE_MAX  # else matrix-free GMRES
    if spec.method in _integrators.IMPLICIT and dense:
        need = 8.0 * (state_dim + 1) ** 2 * 3  # the Jacobian, its LU factors and the batch that builds it
        cap, what = _memory_cap()
        if need > cap:
            raise OptionError(f"integrator {spec.method} needs {need / 1024**3:.3g} GiB for the Jacobian of "
                              f"{state_dim} states, more than {what}; choose an explicit method (rk45, dop853, rk4)")


def _scenario(opts: RunOptions) -> Scenario:
    if isinstance(opts.scenario, Scenario):
        if opts.case is not None or opts.initial is not None:
            raise OptionError("case and initial apply to a scenario file; set them on the Scenario object instead")
        scenario = opts.scenario
    else:
        scenario = load_scenario(opts.scenario, case=opts.case, initial=opts.initial)
    if opts.urdf is not None:
        urdf = str(Path(opts.urdf).expanduser().resolve()) if Path(opts.urdf).exists() else str(opts.urdf)
        arms = tuple(dataclasses.replace(a, robot=urdf, ee_frame=None) for a in scenario.arms)
        scenario = dataclasses.replace(scenario, arms=arms)
    scenario = apply_overrides(scenario, opts.overrides, where="override")
    if opts.truth:
        scenario = dataclasses.replace(scenario, truth={**scenario.truth, **opts.truth})
    return scenario


def prepare(opts: RunOptions = RunOptions(), **options) -> PreparedRun:
    """Load and build everything for one run (raises cooppin errors on bad input).

    ``prepare(controller="pid", duration=2)`` is ``prepare(RunOptions(controller="pid", duration=2))``.
    """
    if options:
        opts = dataclasses.replace(opts, **options)
    scenario = _scenario(opts)
    sim_spec = scenario.simulation
    duration = sim_spec.duration if opts.duration is None else float(opts.duration)
    if not (np.isfinite(duration) and duration > 0):
        raise OptionError(f"duration must be > 0 s, got {duration}")
    log_rate = sim_spec.log_rate if opts.log_rate is None else float(opts.log_rate)
    if not (np.isfinite(log_rate) and log_rate > 0):
        raise OptionError(f"log rate must be > 0 Hz, got {log_rate}")
    check_log_size(scenario, duration, log_rate)
    nominal = build_system(scenario)
    truth = scenario.plant_scenario() if scenario.truth else scenario
    system = nominal if truth is scenario else build_system(truth)
    trajectory = build_trajectory(scenario)
    initial = initial_condition(truth, system, trajectory)
    plant = make_plant(opts.plant or sim_spec.plant, system, sim_spec.proximal_mu)
    controller = _build_controller(opts.controller or sim_spec.controller, scenario, nominal,
                                   from_scenario=opts.controller is None, overridden=tuple(map(str, opts.overrides)))
    controller.null_space = null_space_term(scenario, nominal, initial)
    disturbance = disturbance_from_dict(scenario.disturbance, system.dofs)
    integrator = _integrator(scenario, opts, controller)
    check_integrator(integrator, plant.state_dim + controller.state_dim)
    if integrator.method in _integrators.ADAPTIVE:
        _integrators.solver_class(integrator.method)  # imports scipy.integrate now, not inside the timed run
    run = PreparedRun(scenario, nominal, plant, controller, trajectory, disturbance, initial, integrator, duration,
                      log_rate, opts, _digital(scenario))
    run.simulation  # noqa: B018 - builds the loop now, so that a bad F_Id fails here
    return run


def _digital(scenario: Scenario) -> DigitalControl:
    """The scenario's ``[control]`` options (a bad one named with the scenario file)."""
    try:
        return DigitalControl.from_dict(scenario.control)
    except OptionError as exc:
        raise OptionError(f"{_where(scenario)}{exc}") from None


def _listed(values: np.ndarray | None) -> list[float] | None:
    return None if values is None else [float(v) for v in values]


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for dist in ("cooppin", "pin", "example-robot-data", "yourdfpy", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _sha256(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise OptionError(f"cannot read {path} for the run record: {exc.strerror or exc}") from None


def _mesh_entries(arm) -> list[dict]:
    """Each mesh the arm's URDF names, with the content hash of the file it resolves to here."""
    out = []
    for uri in arm.info.meshes:
        path = _mesh_path(uri, arm.source)
        out.append({"uri": uri, "sha256": _sha256(path) if path is not None else None})
    return out


def _mesh_path(uri: str, source) -> Path | None:
    if uri.startswith("package://"):
        rel = uri[len("package://"):]
        for root in source.package_dirs:
            if (Path(root) / rel).is_file():
                return Path(root) / rel
        return None
    p = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
    p = p if p.is_absolute() else Path(source.urdf).parent / p
    return p if p.is_file() else None


def _robots(run: PreparedRun) -> tuple[dict[str, dict], dict[str, Path]]:
    """Per distinct URDF of the run (nominal and plant): its record copy, hash and meshes.

    Returns:
        Resolved URDF path -> its record copy, hash and meshes; and the files to copy into the record
        (record-relative name -> source).
    """
    robots: dict[str, dict] = {}
    files: dict[str, Path] = {}
    for arm in (*run.nominal.arms, *run.system.arms):
        src = Path(arm.source.urdf)
        key = str(src.resolve())
        if key in robots:
            continue
        digest = _sha256(src)
        rel = f"{URDF_DIR}/{digest[:12]}-{src.name}"
        files[rel] = src
        robots[key] = {"file": rel, "sha256": digest, "meshes": _mesh_entries(arm)}
    return robots, files


def _is_path(robot: str) -> bool:
    return Path(robot).suffix.lower() in (".urdf", ".xml") or "/" in robot or "\\" in robot


def _portable(scenario_dict: dict, robots: dict[str, dict], arms) -> dict:
    """The scenario's arms with URDF paths replaced by the record's copies (names kept)."""
    for entry, arm in zip(scenario_dict["arms"], arms):
        if _is_path(entry["robot"]):
            entry["robot"] = robots[str(Path(arm.source.urdf).resolve())]["file"]
    return scenario_dict


def summary(run: PreparedRun, result: RunResult, robots: dict[str, dict] | None = None) -> dict:
    """The ``summary.json`` of a run: enough to check, replay and re-run it on another machine.

    ``scenario`` is the resolved nominal scenario in the layout of a scenario
    file (:func:`~cooppin.scenario.scenario_to_dict`; URDF paths point at the
    record's copies), ``system`` the plant's resolved arms, payload and grasps
    (what :func:`~cooppin.record.check.check_record` re-derives from), and
    ``initial`` the consistent start.
    """
    if robots is None:
        robots = _robots(run)[0]
    s = run.system
    sc = run.scenario
    truth = sc.plant_scenario() if sc.truth else sc
    arms = []
    for spec, arm in zip(truth.arms, s.arms):
        robot = robots[str(Path(arm.source.urdf).resolve())]
        arms.append({
            "name": arm.name,
            "robot": robot["file"] if _is_path(spec.robot) else spec.robot,
            "urdf": robot["file"],
            "urdf_sha256": robot["sha256"],
            "meshes": robot["meshes"],
            "ee_frame": arm.ee_frame,
            "dof": arm.dof,
            "base_xyz": list(spec.base_xyz),
            "base_rpy": list(spec.base_rpy),
            "grasp_xyz": list(spec.grasp_xyz),
            "grasp_rpy": list(spec.grasp_rpy),
            "elbow": spec.elbow,
            "link_mass_scale": spec.link_mass_scale,
            "link_inertia_scale": spec.link_inertia_scale,
            "link_com_scale": spec.link_com_scale,
            "joints": arm.joint_names,
            "root": arm.root,
            "locked": dict(arm.locked),
        })
    ic = run.initial
    # The integrals need an interval: with fewer than two samples there is none to integrate over.
    metrics = (performance_indices(result.t, result.data["e"]) if result.t.size >= 2
               else {"ISE": None, "IAE": None, "ITAE": None})
    plant: dict = {"name": run.plant.name}
    if isinstance(run.plant, JointSpacePlant):
        plant["baumgarte_kp"], plant["baumgarte_kd"] = run.plant.baumgarte
    if isinstance(run.plant, PinocchioPlant):
        plant["proximal_mu"] = run.plant.mu
    return {
        "status": result.status if result.status in ("ok", "interrupted") else f"stopped: {result.message}",
        "stop_reason": None if result.ok else result.message,
        "stopped_at_s": None if result.ok else result.t_stop,
        "metrics": metrics,
        # a run that stopped early has its integrals over its start only: they compare with no finished run's
        "metrics_partial": not result.ok,
        "metrics_over_s": float(result.t[-1] - result.t[0]) if result.t.size >= 2 else 0.0,
        "controller": run.controller.describe(),
        "plant": plant,
        "integrator": integrator_record(run),
        "control": {**run.digital.to_dict(), "torque_limits": _listed(run.simulation.torque_limits)},
        "batching": result.extra.get("batching"),
        "duration_s": run.duration,
        "log_rate_hz": run.log_rate,
        "samples": int(result.t.size),
        "wall_time_s": result.wall_time_s,
        "rhs_evaluations": result.nfev,
        "jacobians": result.extra.get("njev", 0),  # each one batch of state_dim + 1 states
        "jacobian_states": result.extra.get("jacobian_states", 0),
        "integrator_steps": result.nsteps,
        "max_constraint_violation": {"position": result.max_closure_position, "velocity": result.max_closure_velocity},
        "max_condition_number": {"J_e": result.max_cond_Je, "JoT_Jo": result.max_cond_JoJ},
        "versions": versions(),
        "layout": {"n": s.n, "m": s.m, "dofs": list(s.dofs), "task": s.task.name, "measured": run.digital.sampled},
        "scenario": _portable(sc.to_dict(), robots, run.nominal.arms),
        "scenario_file": None if sc.source is None else Path(sc.source).name,
        "system": {
            "task": truth.task,
            "gravity": list(truth.gravity),
            "payload": dataclasses.asdict(truth.payload),
            "arms": arms,
            "differs_from_nominal": bool(sc.truth),
        },
        "trajectory": run.trajectory.to_dict(),
        "disturbance": run.disturbance.to_dict(),
        "F_Id": run.simulation.F_Id.tolist(),
        "initial": {
            "mode": ic.mode,
            "q0": ic.q0_stacked.tolist(),
            "given_q0": None if ic.given_q0 is None else ic.given_q0.tolist(),
            "pose0": s.task.to_vector(ic.pose0).tolist(),
            "velocity0": ic.velocity0.tolist(),
            "elbow_branches": list(ic.branches),
        },
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else [],
    }


def integrator_record(run: PreparedRun) -> dict:
    """The integrator that ran, for the record: a sampled run's plant is stepped by RK4 between samples.

    A sampled run (``[control].rate_hz > 0``) never uses the adaptive integrator: the plant is
    integrated by classical RK4 in equal steps of at most ``[control].substep`` within each
    control period (:mod:`cooppin.sim.sampled`).
    """
    if not run.digital.sampled:
        return run.integrator.to_dict()
    return {"method": "rk4", "rtol": None, "atol": None, "step": run.digital.substep,
            "between_samples_of_s": run.digital.period}


def simulate(opts: RunOptions = RunOptions(), out: str | Path | None = None,
             progress: bool | None = None, overwrite: bool = False, **options) -> tuple[PreparedRun, RunResult, dict]:
    """Prepare, run and (with ``out``) write the record. Returns (run, result, summary).

    ``simulate(controller="pid", out="runs/pid")`` is ``simulate(RunOptions(controller="pid"), out=...)``.
    An existing record in ``out`` is refused unless ``overwrite`` (see :func:`run_prepared`).
    """
    run = prepare(opts, **options)
    return run_prepared(run, out=out, progress=progress, overwrite=overwrite)


def run_prepared(run: PreparedRun, out: str | Path | None = None, progress: bool | None = None,
                 overwrite: bool = False, on_logged=None) -> tuple[PreparedRun, RunResult, dict]:
    """Run a :class:`PreparedRun` and (with ``out``) write its record, URDF copies included.

    ``on_logged(t, rows)`` sees the logged samples as they are taken (a live viewer's hook,
    see :meth:`~cooppin.sim.loop.Simulation.run`).

    The record is written atomically (see :func:`~cooppin.record.record.write_record`). ``out``
    is checked and locked before the run starts: a folder that holds a record is refused unless
    ``overwrite`` (which replaces the whole folder), and so is a folder another run is writing.
    """
    if out is None:
        result = run.run(progress=progress, on_logged=on_logged)
        robots, files = _robots(run)
        return run, result, summary(run, result, robots)
    with record_lock(out):
        check_record_target(out, overwrite)
        result = run.run(progress=progress, on_logged=on_logged)
        robots, files = _robots(run)
        info = summary(run, result, robots)
        write_record(out, result.t, result.data, run.system.n, run.system.dofs, info, files=files,
                     overwrite=overwrite)
    return run, result, info
