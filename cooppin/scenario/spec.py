"""The scenario: a validated, frozen :class:`Scenario`, and its dictionary form both ways.

:func:`scenario_from_dict` is the one reader of the layout of a scenario file (a
parsed TOML file, or the resolved scenario a run record holds), calling one
reader per table (:mod:`.readers`), and :func:`scenario_to_dict` its one
writer: a resolved scenario has its case chosen (the trajectory and the paper's
vector inline) and every default filled in, so that
``scenario_from_dict(scenario_to_dict(s))`` gives ``s`` back.
:func:`apply_overrides` sets dotted keys (:mod:`.keys`) on that form and reads
it back, so a value the scenario would refuse is refused with the key named.
The file itself is read by :mod:`.load`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cooppin.errors import ScenarioError, name_list
from cooppin.scenario import readers
from cooppin.scenario.keys import set_path
from cooppin.scenario.parts import (
    ELBOW_CHOICES,
    INITIAL_MODES,
    NULL_KD,
    NULL_KP,
    TRUTH_PREFIXES,
    ArmSpec,
    InitialSpec,
    PayloadSpec,
    SimulationSpec,
)
from cooppin.scenario.table import TableReader

__all__ = ["ELBOW_CHOICES", "INITIAL_MODES", "NULL_KD", "NULL_KP", "TRUTH_PREFIXES", "ArmSpec", "InitialSpec",
           "PayloadSpec", "Scenario", "SimulationSpec", "apply_overrides", "scenario_from_dict",
           "scenario_to_dict"]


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
        truth: Where the plant differs from this (nominal) scenario: dotted
            keys into ``payload`` and ``arms`` (``"payload.mass"``,
            ``"arms.*.link_mass_scale"``) -> values. Controllers know the
            nominal scenario; the plant simulates it with these applied.
        control: The ``[control]`` table: how the controller is implemented (rate, delay,
            sensors, torque limits; :class:`~cooppin.sim.digital.DigitalControl`), {} for the
            continuous loop.
    """

    name: str
    source: Path | None
    task: str
    gravity: tuple[float, float, float]
    payload: PayloadSpec
    arms: tuple[ArmSpec, ...]
    case: str | None
    trajectory: dict[str, Any]
    initial: InitialSpec = field(default_factory=InitialSpec)
    paper_q0: tuple[float, ...] | None = None
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    integrator: dict[str, Any] = field(default_factory=dict)
    disturbance: dict[str, Any] = field(default_factory=lambda: {"kind": "paper"})
    controllers: dict[str, Any] = field(default_factory=dict)
    F_Id: tuple[float, ...] | None = None
    truth: dict[str, Any] = field(default_factory=dict)
    control: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario in the layout of a scenario file.

        See :func:`scenario_to_dict`; read back by :func:`scenario_from_dict`.
        """
        return scenario_to_dict(self)

    def plant_scenario(self) -> Scenario:
        """This scenario with :attr:`truth` applied: what the plant simulates."""
        for key in self.truth:
            if not str(key).startswith(TRUTH_PREFIXES):
                raise ScenarioError(f"[truth].{key}: the plant's truth may differ in "
                                    f"{', '.join(TRUTH_PREFIXES)}* only")
        return apply_overrides(dataclasses.replace(self, truth={}), self.truth, where="[truth]")

    def gain_table(self, controller: object, label: str) -> str:
        """The ``[controllers.NAME]`` table a controller reads its gains from.

        Args:
            controller: What the controller was asked by (a name, ``FILE.py:CLASS`` or a class).
            label: The controller class's label (:meth:`Controller.label`).

        Returns:
            ``controller`` when it is a name the scenario has a table for, else ``label``.
        """
        return controller if isinstance(controller, str) and controller in self.controllers else label


def scenario_from_dict(raw: Mapping[str, Any], source: str | Path | None = None, case: str | int | None = None,
                       initial: str | None = None) -> Scenario:
    """A validated :class:`Scenario` from the layout of a scenario file.

    Explained at the top of ``cooppin/scenario/spec.py``.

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


def _drop_none(table: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in table.items() if v is not None}


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The resolved ``scenario`` in the layout of a scenario file (TOML- and JSON-ready).

    Args:
        scenario: The resolved scenario.
    """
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


def apply_overrides(scenario: Scenario, overrides: Mapping[str, Any], where: str = "override") -> Scenario:
    """A new :class:`~cooppin.scenario.spec.Scenario` with the dotted-key ``overrides`` set.

    Args:
        scenario: The scenario to start from (unchanged).
        overrides: Dotted key -> value.
        where: Who asks (named in errors, e.g. a sweep spec file).

    Raises:
        ScenarioError: An unknown key, or a value the scenario reader refuses.
    """
    if not overrides:
        return scenario
    raw = scenario_to_dict(scenario)
    for key, value in overrides.items():
        try:
            set_path(raw, str(key), value)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    try:
        return scenario_from_dict(raw, source=scenario.source)
    except ScenarioError as exc:
        keys = name_list(overrides)
        msg = str(exc)
        if scenario.source is not None and msg.startswith(f"{scenario.source}: "):
            msg = msg[len(f"{scenario.source}: "):]  # the override is at fault, not the file it starts from
        raise ScenarioError(f"{where} ({keys}): {msg}") from None


def _build(path: Path | None, raw: dict[str, Any], case: str | int | None, initial: str | None) -> Scenario:
    """The tables of ``raw`` read in the file's order (one reader each), as one :class:`Scenario`."""
    top = TableReader("top level", raw)
    head = readers.read_head(top.table("scenario"))
    payload = readers.read_payload(top.table("payload"), head.task)
    arms = readers.read_arms(top.value("arms", required=True), head, path)
    n, m = head.n, len(arms)
    mode, q0, paper_q0 = readers.read_initial(top.table("initial", required=False) or {}, n, m)
    chosen = readers.read_case(top, head, case, paper_q0, m)
    simulation = readers.read_simulation(top.table("simulation", required=False) or {}, path)
    integrator = readers.read_integrator(top.table("integrator", required=False) or {})
    disturbance = readers.read_disturbance(top.table("disturbance", required=False), n, m)
    controllers = readers.read_controllers(top.table("controllers", required=False))
    F_Id = readers.read_internal_force(top.table("internal_force", required=False) or {}, n, m)
    control = readers.read_control(top.table("control", required=False) or {})
    truth = readers.read_truth(top.table("truth", required=False))
    top.done()
    scenario = Scenario(name=head.name, source=path, task=head.task, gravity=head.gravity, payload=payload,
                        arms=arms, case=chosen.chosen, trajectory=chosen.trajectory,
                        initial=readers.initial_spec(mode, q0, chosen.paper_q0, initial), paper_q0=chosen.paper_q0,
                        simulation=simulation, integrator=integrator, disturbance=disturbance,
                        controllers=controllers, F_Id=F_Id, truth=truth, control=control)
    if truth:
        scenario.plant_scenario()  # refuse a bad [truth] now, naming this file
    return scenario
