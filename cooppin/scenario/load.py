"""Read a scenario TOML file (stdlib ``tomllib``) into a validated :class:`Scenario`,
and write a resolved scenario back into the same layout.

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
import tomllib
from collections.abc import Mapping
from pathlib import Path

from cooppin.errors import ScenarioError
from cooppin.plants import PLANTS
from cooppin.resources import shipped_scenarios
from cooppin.scenario.overrides import flatten
from cooppin.scenario.spec import (
    ELBOW_CHOICES,
    INITIAL_MODES,
    ArmSpec,
    InitialSpec,
    PayloadSpec,
    Scenario,
    SimulationSpec,
)
from cooppin.sim.trajectories import trajectory_from_dict


class _Table:
    """Take keys from one TOML table, checking types; complain about leftovers."""

    def __init__(self, where: str, table: object):
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
        self.where = where
        self.data = dict(table)
        self.known: list[str] = []

    def _get(self, key: str, required: bool, default):
        self.known.append(key)
        if key not in self.data:
            if required:
                raise ScenarioError(f"{self.where}: missing key {key!r}")
            return default
        return self.data.pop(key)

    def string(self, key: str, required: bool = True, default=None, choices=None):
        value = self._get(key, required, default)
        if value is None:
            return None
        if not isinstance(value, str):
            raise ScenarioError(f"{self.where}.{key} must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ScenarioError(f"{self.where}.{key} = {value!r}; choose one of: {', '.join(map(str, choices))}")
        return value

    def number(self, key: str, required: bool = True, default=None, positive: bool = False):
        value = self._get(key, required, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ScenarioError(f"{self.where}.{key} must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise ScenarioError(f"{self.where}.{key} must be > 0, got {value!r}")
        return float(value)

    def vector(self, key: str, size: int | tuple[int, ...] | None, required: bool = True, default=None):
        value = self._get(key, required, default)
        if value is None:
            return None
        sizes = (size,) if isinstance(size, int) else size
        if not isinstance(value, list) or (sizes is not None and len(value) not in sizes):
            want = "" if sizes is None else f" of {' or '.join(map(str, sizes))} numbers"
            raise ScenarioError(f"{self.where}.{key} must be a list{want}, got {value!r}")
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"{self.where}.{key} must hold finite numbers, got {value!r}")
            out.append(float(v))
        return tuple(out)

    def table(self, key: str, required: bool = True):
        value = self._get(key, required, None)
        return None if value is None else value

    def done(self) -> None:
        if self.data:
            unknown = ", ".join(sorted(self.data))
            raise ScenarioError(f"{self.where}: unknown key(s) {unknown}; known keys: {', '.join(self.known)}")


def resolve_scenario_path(spec: str | Path) -> Path:
    """A scenario path, or the name of a shipped scenario (``"paper"``)."""
    path = Path(spec).expanduser()
    if path.exists() or path.suffix == ".toml" or "/" in str(spec):
        return path
    shipped = shipped_scenarios()
    if str(spec) in shipped:
        return shipped[str(spec)]
    raise ScenarioError(f"{spec!r} is not a file nor a shipped scenario; shipped: {', '.join(shipped)}")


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
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    return scenario_from_dict(raw, source=path, case=case, initial=initial)


def scenario_from_dict(raw: Mapping, source: str | Path | None = None, case: str | int | None = None,
                       initial: str | None = None) -> Scenario:
    """A validated :class:`Scenario` from the layout of a scenario file (see the module docstring).

    Args:
        raw: The parsed file, or :func:`scenario_to_dict`'s output.
        source: The file it came from (names it in errors; relative paths start there).
        case, initial: As for :func:`load_scenario`.
    """
    path = None if source is None else Path(source)
    try:
        return _build(path, dict(raw), case, initial)
    except ScenarioError as exc:
        msg = str(exc)
        if path is None or msg.startswith(str(path)):
            raise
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
            "link_com_scale": a.link_com_scale,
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
                       "controller": sc.simulation.controller, "log_rate": sc.simulation.log_rate},
        "integrator": dict(sc.integrator),
        "disturbance": dict(sc.disturbance),
        "controllers": {k: dict(v) for k, v in sc.controllers.items()},
        "internal_force": {} if sc.F_Id is None else {"F_Id": list(sc.F_Id)},
        "truth": dict(sc.truth),
    })


def _relative_to(path: Path | None, text: str) -> str:
    """A relative file path in a scenario, taken relative to the scenario's folder."""
    p = Path(text).expanduser()
    if path is None or p.is_absolute():
        return str(p) if text.startswith("~") else text
    return str((path.parent / p).resolve())


def _looks_like_path(text: str) -> bool:
    return text.lower().endswith((".urdf", ".xml")) or "/" in text or "\\" in text


def _build(path: Path, raw: dict, case, initial_override) -> Scenario:
    top = _Table("top level", raw)
    head = _Table("[scenario]", top.table("scenario"))
    name = head.string("name")
    task = head.string("task", choices=("planar", "spatial"))
    gravity = head.vector("gravity", 3)
    default_case = head._get("default_case", False, None)
    label = head._get("case", False, None)  # a resolved scenario's chosen case
    head.done()

    pt = _Table("[payload]", top.table("payload"))
    mass = pt.number("mass", positive=True)
    if task == "planar":
        inertia = pt.number("inertia", positive=True)
    else:
        inertia = pt.vector("inertia", (3, 9))
        if len(inertia) == 9:
            inertia = tuple(tuple(inertia[3 * r : 3 * r + 3]) for r in range(3))
    size = pt.vector("size", 3, required=False, default=[1.0, 0.05, 0.05])
    pt.done()
    payload = PayloadSpec(mass=mass, inertia=inertia, size=size)

    arms_raw = top._get("arms", True, None)
    if not isinstance(arms_raw, list) or not arms_raw:
        raise ScenarioError("[[arms]] must list at least one arm")
    arms = []
    for k, entry in enumerate(arms_raw, start=1):
        at = _Table(f"[[arms]] #{k}", entry)
        robot = at.string("robot")
        arms.append(
            ArmSpec(
                name=at.string("name", required=False, default=f"arm{k}"),
                robot=_relative_to(path, robot) if _looks_like_path(robot) else robot,
                ee_frame=at.string("ee_frame", required=False),
                base_xyz=at.vector("base_xyz", 3, required=False, default=[0.0, 0.0, 0.0]),
                base_rpy=at.vector("base_rpy", 3, required=False, default=[0.0, 0.0, 0.0]),
                grasp_xyz=at.vector("grasp_xyz", 3),
                grasp_rpy=at.vector("grasp_rpy", 3, required=False, default=[0.0, 0.0, 0.0]),
                elbow=at.string("elbow", required=False, default="outward", choices=ELBOW_CHOICES),
                q_seed=at.vector("q_seed", None, required=False),
                link_mass_scale=at.number("link_mass_scale", required=False, default=1.0, positive=True),
                link_inertia_scale=at.number("link_inertia_scale", required=False, default=1.0, positive=True),
                link_com_scale=at.number("link_com_scale", required=False, default=1.0, positive=True),
            )
        )
        at.done()
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise ScenarioError(f"arm names must be unique, got {names}")

    it = _Table("[initial]", top.table("initial", required=False) or {})
    mode = it.string("mode", required=False, default="ik", choices=INITIAL_MODES)
    q0 = it.vector("q0", None, required=False)
    paper_q0 = it.vector("paper_q0", None, required=False)  # a resolved scenario's
    it.done()

    trajectory = top.table("trajectory", required=False)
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
            raise ScenarioError(f"no case {chosen!r}; cases: {', '.join(map(str, cases))}")
        ct = _Table(f"[cases.{chosen}]", cases[chosen])
        case_traj = ct.table("trajectory", required=trajectory is None)
        paper_q0 = ct.vector("paper_q0", None, required=False)
        ct.done()
        trajectory = case_traj if case_traj is not None else trajectory
    elif case is not None and str(case) != chosen:
        raise ScenarioError(f"case {case!r} asked for, but the scenario has no [cases]")
    if trajectory is None:
        raise ScenarioError("no [trajectory] (or [cases.N].trajectory) given")
    if not isinstance(trajectory, Mapping):
        raise ScenarioError("trajectory must be a table with a kind")
    trajectory_from_dict(trajectory)  # validate now, build later

    st = _Table("[simulation]", top.table("simulation", required=False) or {})
    default_sim = SimulationSpec()
    controller = st.string("controller", required=False, default=default_sim.controller)
    if ".py:" in controller:  # a controller class in a file, relative to the scenario
        file, _, cls = controller.rpartition(":")
        controller = f"{_relative_to(path, file)}:{cls}"
    simulation = SimulationSpec(
        duration=st.number("duration", required=False, default=default_sim.duration, positive=True),
        plant=st.string("plant", required=False, default=default_sim.plant, choices=tuple(PLANTS)),
        controller=controller,
        log_rate=st.number("log_rate", required=False, default=default_sim.log_rate, positive=True),
    )
    st.done()
    integrator = top.table("integrator", required=False) or {}
    if not isinstance(integrator, Mapping):
        raise ScenarioError("[integrator] must be a table")
    unknown = set(integrator) - {"method", "rtol", "atol", "step"}
    if unknown:
        raise ScenarioError(f"[integrator]: unknown key(s) {', '.join(sorted(unknown))}; "
                            "known keys: method, rtol, atol, step")
    disturbance = top.table("disturbance", required=False) or {"kind": "paper"}
    if not isinstance(disturbance, Mapping):
        raise ScenarioError("[disturbance] must be a table")
    controllers = top.table("controllers", required=False) or {}
    if not isinstance(controllers, Mapping) or any(not isinstance(v, Mapping) for v in controllers.values()):
        raise ScenarioError("[controllers] must hold [controllers.NAME] tables")
    ft = _Table("[internal_force]", top.table("internal_force", required=False) or {})
    F_Id = ft.vector("F_Id", None, required=False)
    ft.done()
    truth_raw = top.table("truth", required=False) or {}
    if not isinstance(truth_raw, Mapping):
        raise ScenarioError("[truth] must be a table of dotted keys")
    truth = flatten(truth_raw)
    top.done()

    if initial_override is not None:
        if initial_override not in INITIAL_MODES:
            raise ScenarioError(f"initial mode {initial_override!r}; choose one of: {', '.join(INITIAL_MODES)}")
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
    )
    if truth:
        scenario.plant_scenario()  # refuse a bad [truth] now, naming this file
    return scenario
