"""The paper's Results (tasks 1A, 1B, 2A, 2B) emerge from the Khepera network in the harness."""

import pytest

from nad.services.organization.harness import run_task

# "&" groups may switch on together; the groups must follow each other in this order.
DELIVER_TAIL = [
    {"doArmUp"},
    {"searchTarget"},
    {"approachTarget", "pursueTarget"},
    {"encloseTarget"},
    {"closeGripper"},
    {"secureTarget"},
    {"searchGround"},
    {"approachGround", "pursueGround"},
    {"dropTarget"},
    {"openGripper"},
    {"freeArm"},
]
INTERLEAVE = {"exploreTarget", "exploreGround", "avoidObstaclesTarget", "avoidObstaclesGround"}
PUSH_EXCLUDED = [
    "closeGripper",
    "successCloseGripper",
    "secureTarget",
    "successSecureTarget",
    "pursueGround",
    "successPursueGround",
    "dropTarget",
    "successDropTarget",
    "openGripper",
    "successOpenGripper",
    "freeArm",
    "successFreeArm",
]


@pytest.fixture(scope="module")
def runs():
    return {name: run_task(name) for name in ("1A", "1B", "2A", "2B")}


def assert_order(run, groups):
    expected = set().union(*groups)
    onsets = {label: run.onset(label) for label in expected}
    missing = [label for label, step in onsets.items() if step is None]
    assert not missing, f"never switched on: {missing}"
    for earlier, later in zip(groups, groups[1:], strict=False):
        assert max(onsets[x] for x in earlier) < min(onsets[y] for y in later), (
            earlier,
            later,
            onsets,
        )
    unexpected = set(run.onsets()) - expected - INTERLEAVE
    assert not unexpected, f"unexpected motor neurons: {unexpected}"
    for label in expected:
        assert run.on_periods(label) == 1, f"{label} ran {run.on_periods(label)} times"


def assert_goal_done(run, sources):
    assert run.reached_step is not None
    idx = run.core.net.index
    for label in sources:
        assert run.u[-1, idx[label]] > 0, f"{label} not active at the end"
        assert run.m[-1, idx[label]] < 0, f"source {label} still on at the end"
    assert not (run.u[-1, run.core.net.of_category("motor")] > 0).any()


def test_1A_deliver_from_empty_gripper_and_low_arm(runs):
    run = runs["1A"]
    assert_order(run, [{"determineGreenTarget", "determineLightblueGround"}, *DELIVER_TAIL])
    assert run.onset("exploreTarget") is not None  # the target was out of view at first
    assert_goal_done(run, ["iDeterminedGreenTarget", "iDeterminedLightblueGround", "iDelivered"])
    assert [run.labels[i] for i in (87, 92, 104)] == [
        "iDeterminedGreenTarget",
        "iDeterminedLightblueGround",
        "iDelivered",
    ]


def test_1B_sets_the_red_brick_down_before_raising_the_arm(runs):
    run = runs["1B"]
    assert_order(
        run,
        [
            {"determineGreenTarget", "determineLightblueGround"},
            {"doArmDown"},
            {"doHandsSpread"},
            *DELIVER_TAIL,
        ],
    )
    assert_goal_done(run, ["iDeterminedGreenTarget", "iDeterminedLightblueGround", "iDelivered"])


def test_1A_and_1B_share_the_motivation_pattern(runs):
    a, b = runs["1A"], runs["1B"]
    motivated_a = {i for i in range(106) if (a.m[:, i] > 0).any()}
    motivated_b = {i for i in range(106) if (b.m[:, i] > 0).any()}
    assert motivated_a == motivated_b
    assert 76 in motivated_a  # doArmDown is motivated in 1A too ...
    assert a.onset("doArmDown") is None  # ... but has no context there


def test_2A_push_never_moves_the_gripper_nor_motivates_its_neurons(runs):
    run = runs["2A"]
    assert_order(
        run,
        [
            {"determineBlueTarget", "determineLightyellowGround"},
            {"doArmUp"},
            {"searchTarget"},
            {"approachTarget", "pursueTarget"},
            {"encloseTarget"},
            {"searchGround"},
            {"approachGround"},
        ],
    )
    idx = run.core.net.index
    for label in PUSH_EXCLUDED:
        assert (run.m[:, idx[label]] < 0).all(), f"{label} was motivated in push"
        assert (run.u[:, idx[label]] < 0).all(), f"{label} was active in push"
    assert run.onset("doHandsSpread") is None
    assert_goal_done(run, ["iDeterminedBlueTarget", "iDeterminedLightyellowGround", "iPushed"])
    assert (run.u[:, idx["iDelivered"]] < 0).all()


def test_2B_deliver_blue_to_lightyellow(runs):
    run = runs["2B"]
    assert_order(run, [{"determineBlueTarget", "determineLightyellowGround"}, *DELIVER_TAIL])
    assert_goal_done(run, ["iDeterminedBlueTarget", "iDeterminedLightyellowGround", "iDelivered"])
    assert run.world.in_front == "blue" and run.world.held is None


def test_shared_path_of_2A_and_2B_is_identical_until_enclose(runs):
    a, b = runs["2A"], runs["2B"]
    for label in ("doArmUp", "searchTarget", "approachTarget", "encloseTarget"):
        assert a.onset(label) is not None and b.onset(label) is not None
    # the decision after enclosing depends on motivation only
    assert a.onset("closeGripper") is None and b.onset("closeGripper") is not None
    assert a.onset("searchGround") < b.onset("searchGround")


@pytest.mark.parametrize("task", ["1A", "1B", "2A"])
@pytest.mark.parametrize(
    "world",
    [
        {
            "arm_steps": 25,
            "finger_steps": 20,
            "see_target_after": 60,
            "see_ground_after": 50,
            "speed": 0.0015,
        },
        {
            "arm_steps": 2,
            "finger_steps": 1,
            "see_target_after": 1,
            "see_ground_after": 1,
            "speed": 0.02,
        },
    ],
    ids=["slow-world", "fast-world"],
)
def test_sequences_survive_slower_and_faster_worlds(task, world):
    run = run_task(task, 3000, **world)
    assert run.reached_step is not None
    assert all(run.on_periods(label) == 1 for label in run.onsets())
    assert run.onsets()[2 if task != "1B" else 4] == "doArmUp"
