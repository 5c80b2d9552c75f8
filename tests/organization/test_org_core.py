"""OrganizationCore: goals, resets, stalls, context vs. motivation, determinism."""

import numpy as np
import pytest

from nad.bus_schemas import GoalRequest, GripperState, Header
from nad.services.organization.core import OrganizationCore
from nad.services.organization.harness import TASKS, drive, run_task
from nad.services.organization.scripted_world import ScriptedWorld


@pytest.fixture(scope="module")
def net():
    return OrganizationCore.from_file().net


def make_core(net, seed=None):
    return OrganizationCore(net, seed=seed)


def set_goal(core, goal, **params):
    reply = core.request(GoalRequest(action="set", goal=goal, params=params))
    assert reply.accepted, reply.message
    return reply


def test_context_without_motivation_leaves_motors_off(net):
    core = make_core(net)
    world = ScriptedWorld(arm=1.0, opening=1.0)  # doArmUp's context (gripper spread) holds
    us, ms, transitions, _, _ = drive(core, world, 150)
    assert transitions == []
    u = np.array(us)
    assert u[-1, net.index["handsSpread"]] > 0 and u[-1, net.index["armDown"]] > 0
    assert (u[:, net.of_category("motor")] < 0).all()
    assert (np.array(ms) < 0).all()


def test_context_without_motivation_inside_a_task(net):
    run = run_task("1A", core=make_core(net))
    red = net.index["determineRedTarget"]
    assert (run.u[:, net.index["default"]] > 0).any()  # its context was there
    assert (run.m[:, red] < 0).all() and (run.u[:, red] < 0).all()


def test_motivation_without_context_leaves_motor_off(net):
    run = run_task("1A", core=make_core(net))
    arm_down = net.index["doArmDown"]
    assert (run.m[:, arm_down] > 0).any()
    assert (run.u[:, arm_down] < 0).all()


@pytest.mark.parametrize(
    "task, stall, stuck",
    [
        ("1A", "arm", "doArmUp"),
        ("1A", "target", "searchTarget"),
        ("1A", "approach", "approachTarget"),
        ("1B", "gripper", "doHandsSpread"),
    ],
)
def test_stalled_world_keeps_the_motor_on_and_never_reaches_the_goal(net, task, stall, stuck):
    run = run_task(task, 400, core=make_core(net), stall=frozenset({stall}))
    assert run.reached_step is None
    assert run.u[-1, net.index[stuck]] > 0
    assert run.on_periods(stuck) == 1
    assert not any(e.state == "reached" for e in run.events)


def test_goal_changed_mid_sequence_ends_in_the_new_goal(net):
    core = make_core(net)
    task = TASKS["1A"]
    world = ScriptedWorld(**task.world)
    set_goal(core, "deliver", object="green", ground="lightblue")
    _, _, tr1, ev1, reached1 = drive(core, world, 80)
    assert reached1 is None and any(t.label == "approachTarget" and t.on for t in tr1)
    set_goal(core, "push", object="green", ground="lightyellow")
    us, _, tr2, ev2, reached2 = drive(core, world, 600, stop_when_reached=30)
    assert [e.state for e in ev2][:2] == ["cancelled", "active"]
    assert ev2[0].goal == "deliver" and ev2[1].goal == "push"
    assert reached2 is not None
    u = np.array(us)
    assert u[-1, net.index["iPushed"]] > 0 and u[-1, net.index["iDelivered"]] < 0
    assert u[-1, net.index["iDeterminedLightyellowGround"]] > 0
    assert {t.label for t in tr2 if t.on} >= {
        "determineLightyellowGround",
        "encloseTarget",
        "approachGround",
    }


def test_cancel_brings_every_motor_neuron_to_rest(net):
    core = make_core(net)
    world = ScriptedWorld(**TASKS["1A"].world)
    set_goal(core, "deliver", object="green", ground="lightblue")
    us, _, _, _, _ = drive(core, world, 70)
    assert (np.array(us)[-1, net.of_category("motor")] > 0).any()
    reply = core.request(GoalRequest(action="cancel"))
    assert reply.accepted and reply.goal == "deliver"
    us, ms, transitions, events, _ = drive(core, world, 120)
    assert [e.state for e in events] == ["cancelled"]
    u, m = np.array(us), np.array(ms)
    assert (u[:, net.of_category("motor")] < 0).all()  # off from the first step after cancel
    assert (m < 0).all()
    assert all(not t.on for t in transitions)
    assert core.inputs.target_color is None


def test_request_takes_effect_at_the_next_step(net):
    core = make_core(net)
    reply = set_goal(core, "deliver", object="green", ground="lightblue")
    assert reply.sources == [87, 92, 104]
    assert (core.dyn.m < 0).all()  # nothing happened yet
    res = core.step()
    assert [e.state for e in res.events] == ["active"] and res.events[0].sources == [87, 92, 104]
    assert (core.dyn.s_mot[[87, 92, 104]] > 0).all()


@pytest.mark.parametrize(
    "goal, params, mentions",
    [
        ("fly", {}, "valid goals"),
        ("deliver", {"object": "green"}, "needs parameter 'ground'"),
        ("deliver", {"object": "purple", "ground": "lightblue"}, "valid: any, red, green, blue"),
        ("raise_arm", {"speed": "2"}, "no parameter 'speed'"),
    ],
)
def test_bad_goals_are_rejected_with_what_is_valid(net, goal, params, mentions):
    core = make_core(net)
    reply = core.request(GoalRequest(action="set", goal=goal, params=params))
    assert not reply.accepted and mentions in reply.message
    assert core.step().events == []


def test_missing_input_keeps_the_last_value(net):
    core = make_core(net)
    hdr = Header(stamp=0, seq=0, source="t")
    core.step(gripper=GripperState(header=hdr, arm=0.0, opening=1.0, object_present=False))
    for _ in range(10):
        res = core.step(gripper=None, detections=None, motion=None)
    assert res.u[net.index["armUp"]] > 0 and res.u[net.index["handsSpread"]] > 0
    assert res.u[net.index["armDown"]] < 0


def test_same_seed_gives_the_same_run_and_noise_changes_little(net):
    a = run_task("1A", core=make_core(net, seed=3))
    b = run_task("1A", core=make_core(net, seed=3))
    c = run_task("1A", core=make_core(net, seed=4))
    assert np.array_equal(a.u, b.u) and np.array_equal(a.m, b.m)
    assert not np.array_equal(a.u, c.u)
    assert a.onsets() == c.onsets()


@pytest.mark.parametrize(
    "goal, params, world, intention",
    [
        ("raise_arm", {}, {"arm": 1.0}, "iRaisedArm"),
        ("lower_arm", {}, {"arm": 0.0}, "iLoweredArm"),
        ("determine_ground", {"ground": "lightgreen"}, {}, "iDeterminedLightgreenGround"),
        ("find_target", {"object": "red"}, {"arm": 1.0}, "iFoundTarget"),
        ("approach_target", {"object": "any"}, {"arm": 1.0}, "iApproachedTarget"),
        ("grasp", {"object": "blue"}, {"arm": 1.0}, "iGrasped"),
    ],
)
def test_single_and_partial_goals_reach_their_intention(net, goal, params, world, intention):
    core = make_core(net)
    set_goal(core, goal, **params)
    us, _, _, events, reached = drive(core, ScriptedWorld(**world), 500, stop_when_reached=5)
    assert reached is not None, f"{goal} not reached"
    assert np.array(us)[-1, net.index[intention]] > 0


def test_core_identity(net):
    core = make_core(net)
    assert core.labels[0] == "default" and len(core.labels) == 106
    assert core.network_hash == net.sha256
    assert "deliver" in core.goal_names() and "push" in core.goal_names()


def test_a_behavior_without_progress_regenerates_the_sequence_then_fails_the_goal(net):
    """Conditions of dissatisfaction: the target never appears, so searchTarget stays on past
    its patience; the sequence is regenerated once from the current context, then the goal
    fails with the behavior named, and every motor neuron comes to rest."""
    patience, retries = (
        net.dissatisfaction.patience[net.index["searchTarget"]],
        net.dissatisfaction.retries,
    )
    assert patience > 0 and retries == 1
    core = make_core(net)
    world = ScriptedWorld(**TASKS["1A"].world, stall=frozenset({"target"}))
    set_goal(core, "deliver", object="green", ground="lightblue")
    us, _, _, events, reached = drive(core, world, 2 * patience + 300)
    states = [e.state for e in events]
    assert reached is None and states[0] == "active"
    assert states[1:] == ["regenerated", "failed"]
    regenerated, failed = events[1], events[2]
    assert "searchTarget" in regenerated.reason and "searchTarget" in failed.reason
    assert patience < regenerated.step < failed.step and failed.step - regenerated.step > patience
    assert "1 regeneration" in failed.reason
    u = np.array(us)
    assert (u[failed.step + 5 :, net.of_category("motor")] < 0).all()  # at rest after the failure
    assert core.goal is None


def test_patience_is_validated_in_the_network_file():
    import tomllib

    from nad.services.organization.core import DEFAULT_NETWORK
    from nad.services.organization.network import NetworkError, compile_network

    data = tomllib.loads(DEFAULT_NETWORK.read_text())
    data["dissatisfaction"] = {"patience": -1}
    with pytest.raises(NetworkError) as info:
        compile_network(data)
    assert info.value.rule == "dissatisfaction"
    data["dissatisfaction"] = {"patience": 10, "retries": 0}
    data["neuron"][0]["patience"] = 5  # 'default' is no motor neuron
    with pytest.raises(NetworkError) as info:
        compile_network(data)
    assert info.value.rule == "dissatisfaction" and info.value.neuron == "default"
    del data["neuron"][0]["patience"]
    motor = next(n for n in data["neuron"] if n["label"] == "doArmUp")
    motor["patience"] = 0  # never dissatisfied
    net = compile_network(data)
    assert net.dissatisfaction.patience[net.index["doArmUp"]] == 0
    assert net.dissatisfaction.patience[net.index["searchTarget"]] == 10
    assert net.dissatisfaction.patience[net.index["default"]] == 0
