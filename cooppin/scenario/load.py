"""Read a scenario TOML file (stdlib ``tomllib``) into a validated :class:`Scenario`.

Every problem is a one-line :class:`~cooppin.errors.ScenarioError` naming the
file and the key: unknown keys (with the known ones listed), wrong types or
shapes, non-finite numbers, values out of range.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from cooppin.errors import ScenarioError
from cooppin.resources import shipped_scenarios
from cooppin.scenario.spec import (
    CONTROLLERS,
    ELBOW_CHOICES,
    INITIAL_MODES,
    PLANTS,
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
    try:
        return _build(path, raw, case, initial)
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def _build(path: Path, raw: dict, case, initial_override) -> Scenario:
    top = _Table("top level", raw)
    head = _Table("[scenario]", top.table("scenario"))
    name = head.string("name")
    task = head.string("task", choices=("planar", "spatial"))
    gravity = head.vector("gravity", 3)
    default_case = head._get("default_case", False, None)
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
        arms.append(
            ArmSpec(
                name=at.string("name", required=False, default=f"arm{k}"),
                robot=at.string("robot"),
                ee_frame=at.string("ee_frame", required=False),
                base_xyz=at.vector("base_xyz", 3, required=False, default=[0.0, 0.0, 0.0]),
                base_rpy=at.vector("base_rpy", 3, required=False, default=[0.0, 0.0, 0.0]),
                grasp_xyz=at.vector("grasp_xyz", 3),
                grasp_rpy=at.vector("grasp_rpy", 3, required=False, default=[0.0, 0.0, 0.0]),
                elbow=at.string("elbow", required=False, default="outward", choices=ELBOW_CHOICES),
                q_seed=at.vector("q_seed", None, required=False),
            )
        )
        at.done()
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise ScenarioError(f"arm names must be unique, got {names}")

    it = _Table("[initial]", top.table("initial", required=False) or {})
    mode = it.string("mode", required=False, default="ik", choices=INITIAL_MODES)
    q0 = it.vector("q0", None, required=False)
    it.done()

    trajectory = top.table("trajectory", required=False)
    cases = top.table("cases", required=False)
    paper_q0 = None
    chosen = None
    if cases is not None:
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
    elif case is not None:
        raise ScenarioError(f"case {case!r} asked for, but the scenario has no [cases]")
    if trajectory is None:
        raise ScenarioError("no [trajectory] (or [cases.N].trajectory) given")
    if not isinstance(trajectory, Mapping):
        raise ScenarioError("trajectory must be a table with a kind")
    trajectory_from_dict(trajectory)  # validate now, build later

    st = _Table("[simulation]", top.table("simulation", required=False) or {})
    default_sim = SimulationSpec()
    simulation = SimulationSpec(
        duration=st.number("duration", required=False, default=default_sim.duration, positive=True),
        plant=st.string("plant", required=False, default=default_sim.plant, choices=PLANTS),
        controller=st.string("controller", required=False, default=default_sim.controller, choices=CONTROLLERS),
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
    unknown = set(controllers) - set(CONTROLLERS)
    if unknown:
        raise ScenarioError(f"[controllers]: unknown controller(s) {', '.join(sorted(unknown))}; "
                            f"known: {', '.join(CONTROLLERS)}")
    ft = _Table("[internal_force]", top.table("internal_force", required=False) or {})
    F_Id = ft.vector("F_Id", None, required=False)
    ft.done()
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
    return Scenario(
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
    )
