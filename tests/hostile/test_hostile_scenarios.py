"""Class 1, typed values: every key of a scenario is checked for type, finiteness and range, and
every refusal names the scenario file and the key (gain tables, starts and grasps included)."""

from __future__ import annotations

import pytest

from .conftest import DELETE, cli, refused, write_scenario

# (dotted key in the paper scenario, hostile value, what the one line must name besides the file)
TYPED = [
    ("controllers.npid.kp", "fast", "[controllers.npid].kp"),
    ("controllers.npid.k0", {"x": 1}, "[controllers.npid].k0"),
    ("controllers.npid.kp", True, "[controllers.npid].kp"),
    ("controllers.npid.kp", float("nan"), "[controllers.npid].kp"),
    ("controllers.npid.k1", 1e300, "[controllers.npid].k1"),
    ("controllers.npid.kp", [1.0, 2.0], "[controllers.npid].kp"),
    ("controllers.npid.force_ki", [1.0] * 5, "[controllers.npid].force_ki"),
    ("controllers.npid.kd", -3.0, "[controllers.npid].kd"),
    ("controllers.cnn.order", "six", "[controllers.cnn].order"),
    ("simulation.duration", "long", "[simulation].duration"),
    ("simulation.duration", float("inf"), "[simulation].duration"),
    ("simulation.log_rate", 1e12, "[simulation].log_rate"),
    ("simulation.plant", 3, "[simulation].plant"),
    ("integrator", {"method": "lsoda", "rtol": 1e-300}, "[integrator].rtol"),
    ("integrator", {"method": "euler"}, "[integrator].method"),
    ("integrator", {"step": {"a": 1}}, "[integrator].step"),
    ("disturbance.scale", "big", "[disturbance].scale"),
    ("disturbance.scale", 1e308, "[disturbance].scale"),
    ("cases.2.trajectory", {"kind": "circle", "center": [0.0, 1.65], "radius": "r", "omega": 1.0},
     "[cases.2].trajectory.radius"),
    ("cases.2.trajectory", {"kind": "circle", "center": [0.0, 1.65], "radius": 0.1, "omega": 1e308},
     "[cases.2].trajectory.omega"),
    ("cases.2.paper_q0", [1.0] * 5, "[cases.2].paper_q0"),
    ("payload.mass", -1.0, "[payload].mass"),
    ("payload.mass", 1e308, "[payload].mass"),
    ("payload.size", [1.0, -0.1, 0.1], "[payload].size"),
    ("scenario.gravity", [0.0, float("nan"), 0.0], "[scenario].gravity"),
    ("scenario.gravity", [0.0, -1e308, 0.0], "[scenario].gravity"),
    ("scenario.default_case", {"a": 1}, "[scenario].default_case"),
    ("arms.0.base_xyz", [1e308, 0.0, 0.0], "[[arms]] #1.base_xyz"),
    ("arms.0.base_rpy", [0.0, 0.0, float("inf")], "[[arms]] #1.base_rpy"),
    ("arms.0.grasp_rpy", [0.1, 0.0, 0.0], "[[arms]] #1 (arm1).grasp_rpy"),
    ("arms.0.q_seed", [1.0, 2.0], "[[arms]] #1.q_seed"),
    ("arms.0.link_mass_scale", 1e308, "[[arms]] #1.link_mass_scale"),
    ("arms.0.link_com_scale", 0.0, "[[arms]] #1.link_com_scale"),
    ("arms.0.name", "arm:1", "[[arms]] #1.name"),
    ("arms.0.robot", 5, "[[arms]] #1.robot"),
    ("arms.0.ee_frame", "gripper", "[[arms]] #1 (arm1)"),
    ("arms.1.elbow", "sideways", "[[arms]] #2.elbow"),
    ("initial", {"mode": "q", "q0": [1e308] * 6}, "[initial].q0"),
    ("initial", {"mode": "q", "q0": [0.0] * 5}, "[initial].q0"),
    ("internal_force.F_Id", [1.0] * 5, "[internal_force].F_Id"),
    ("internal_force.F_Id", [1e308] * 6, "[internal_force].F_Id"),
    ("truth", {"payload.mass": "heavy"}, "[truth] (payload.mass)"),
    ("truth", {"arms.*.link_mass_scale": 1e308}, "[truth] (arms.*.link_mass_scale)"),
    ("payload.extra", 1.0, "[payload]: unknown key(s) extra"),
    ("payload.mass", DELETE, "[payload]: missing key 'mass'"),
]


@pytest.mark.parametrize("key, value, named", TYPED, ids=[f"{k}={v!r}"[:50] for k, v, _ in TYPED])
def test_a_bad_value_names_the_file_and_the_key(tmp_path, key, value, named):
    """Pure Python: the one reader and run preparation refuse it with one line naming both."""
    from cooppin.errors import InputError
    from cooppin.runner import RunOptions, prepare

    path = write_scenario(tmp_path, {key: value})
    controller = "cnn" if key.startswith("controllers.cnn") else None
    with pytest.raises(InputError) as info:
        prepare(RunOptions(scenario=path, controller=controller))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: "), message
    assert message.count(str(path)) == 1, message  # named once
    assert named in message, (named, message)


START_AND_CLOSURE = [
    # an unreachable start: the payload's path starts 100 m up
    ({"cases.2.trajectory": {"kind": "constant", "value": [0.0, 100.0, 0.0]}},
     ("unreachable start", "[[arms]] #1 (arm1).base_xyz / grasp_xyz")),
    # grasp offsets that do not close the chain at the paper's q(0)
    ({"arms.1.grasp_xyz": [0.7, 0.0, 0.0], "initial.mode": "paper"},
     ("[cases.2].paper_q0", "does not close the chain", "[[arms]] #2 (arm2).grasp_xyz")),
]


@pytest.mark.parametrize("edits, needles", START_AND_CLOSURE, ids=["unreachable-start", "open-chain"])
def test_start_and_closure_refusals_name_file_and_key(tmp_path, edits, needles):
    path = write_scenario(tmp_path, edits)
    proc = cli("simulate", "--scenario", path, "--quiet", cwd=tmp_path)
    refused(proc, str(path), *needles)


CLI_TYPED = [
    ("controllers.npid.kp", "fast", "[controllers.npid].kp"),
    ("controllers.npid.k0", {"x": 1}, "[controllers.npid].k0"),
    ("controllers.npid.kp", [1.0, 2.0], "[controllers.npid].kp: gain kbar_p needs 1 or 3 values"),
    ("arms.0.base_xyz", [1e308, 0.0, 0.0], "[[arms]] #1.base_xyz"),
    ("simulation.duration", "long", "[simulation].duration"),
]


@pytest.mark.parametrize("key, value, named", CLI_TYPED, ids=[k for k, _, _ in CLI_TYPED])
def test_simulate_refuses_a_bad_value_in_one_line(tmp_path, key, value, named):
    path = write_scenario(tmp_path, {key: value})
    out = tmp_path / "run"
    proc = cli("simulate", "--scenario", path, "--out", out, cwd=tmp_path)
    refused(proc, str(path), named)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [path.name]


@pytest.mark.parametrize("key, value, named", [
    ("controllers.npid.kp", "fast", "[controllers.npid].kp"),
    ("controllers.npid.k0", {"x": 1}, "[controllers.npid].k0"),
    ("controllers.pid.kd", [1.0, 2.0], "[controllers.pid].kd"),
], ids=["kp-string", "k0-table", "pid-kd-length"])
def test_check_gains_refuses_a_bad_gain_in_one_line(tmp_path, key, value, named):
    path = write_scenario(tmp_path, {key: value})
    controller = key.split(".")[1]
    proc = cli("check-gains", "--scenario", path, "--controller", controller, "--no-simulate", cwd=tmp_path)
    refused(proc, str(path), named)


@pytest.mark.parametrize("content, needle", [
    (b"[scenario]\nname = \"\xff\xfe\"\n", "not UTF-8"),
    (b"a = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "nested too deeply"),
    (b"[scenario\nname = 1", "invalid TOML"),
    (b"", "missing key 'scenario'"),
], ids=["not-utf8", "deep-nesting", "invalid", "empty"])
def test_a_file_that_is_not_a_scenario(tmp_path, content, needle):
    from cooppin.errors import ScenarioError
    from cooppin.scenario import load_scenario

    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=needle) as info:
        load_scenario(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_folder_or_a_device_is_not_a_scenario(tmp_path):
    refused(cli("simulate", "--scenario", tmp_path, cwd=tmp_path), "not a regular file")
    refused(cli("simulate", "--scenario", "/dev/zero"), "not a regular file")
