"""The declarative stimulus mapping: predicates, the perceptual thresholds, vetoes."""

import numpy as np
import pytest

from nad.bus_schemas import Detection, Detections, GripperState, Header, MotionState
from nad.services.organization.core import OrganizationCore
from nad.services.organization.stimuli import Inputs, PredicateError, parse_condition

HDR = Header(stamp=0, seq=0, source="t")


def grip(arm, opening, present=False):
    return GripperState(header=HDR, arm=arm, opening=opening, object_present=present)


@pytest.fixture(scope="module")
def core_stimuli():
    core = OrganizationCore.from_file()
    return core.net, core.stimuli


def stimulus(net, smap, inputs, label):
    out = np.zeros(net.n)
    smap.apply(inputs, out)
    return out[net.index[label]]


@pytest.mark.parametrize(
    "arm, opening, on",
    [
        (0.05, 0.95, {"armUp", "handsSpread"}),
        (0.95, 0.05, {"armDown", "handsTied"}),
        (0.5, 0.6, {"handsOpen"}),
        (0.1, 0.1, {"handsOpen"}),
        (0.91, 0.9, {"armDown", "handsOpen"}),
    ],
)
def test_gripper_thresholds_drive_the_percepts(core_stimuli, arm, opening, on):
    net, smap = core_stimuli
    inputs = Inputs(gripper=grip(arm, opening))
    for label in ("handsTied", "handsSpread", "handsOpen", "armUp", "armDown"):
        expected = 0.75 if label in on else 0.0
        assert stimulus(net, smap, inputs, label) == expected, label


def test_no_gripper_message_means_no_percept(core_stimuli):
    net, smap = core_stimuli
    assert all(
        stimulus(net, smap, Inputs(), lbl) == 0.0 for lbl in ("armUp", "armDown", "handsTied")
    )


def test_detection_of_the_current_target_colour_lifts_the_search_veto(core_stimuli):
    net, smap = core_stimuli
    dets = Detections(
        header=HDR,
        image_stamp=0,
        detections=[
            Detection(color="red", kind="object", visible=True, area=0.1),
            Detection(color="green", kind="ground", visible=True, area=0.3),
        ],
    )
    assert (
        stimulus(net, smap, Inputs(detections=dets, target_color="green"), "successSearchTarget")
        == -0.35
    )
    assert (
        stimulus(net, smap, Inputs(detections=dets, target_color="red"), "successSearchTarget")
        == 0.0
    )
    assert stimulus(net, smap, Inputs(detections=dets, target_color="any"), "targetRemote") == 0.75
    assert stimulus(net, smap, Inputs(detections=dets), "targetRemote") == 0.0  # no colour yet


def test_motion_state_and_internal_colour_bind_to_their_success_neurons(core_stimuli):
    net, smap = core_stimuli
    reached = Inputs(motion=MotionState(header=HDR, target_reached=True))
    assert stimulus(net, smap, reached, "successApproachTarget") == 0.0
    assert stimulus(net, smap, reached, "successPursueTarget") == 0.0
    assert stimulus(net, smap, reached, "successApproachGround") == -0.35
    assert stimulus(net, smap, Inputs(ground_color="lightblue"), "successLightblueGround") == 0.0
    assert stimulus(net, smap, Inputs(ground_color="lightblue"), "successLightgreenGround") == -0.35


def test_close_gripper_event_needs_an_object_stopped_between_the_fingers(core_stimuli):
    net, smap = core_stimuli
    assert stimulus(net, smap, Inputs(gripper=grip(1.0, 0.6, True)), "successCloseGripper") == 0.0
    assert (
        stimulus(net, smap, Inputs(gripper=grip(1.0, 0.6, False)), "successCloseGripper") == -0.35
    )
    assert stimulus(net, smap, Inputs(gripper=grip(1.0, 0.05, False)), "successCloseGripper") == 0.0


@pytest.mark.parametrize(
    "text, mentions",
    [
        ("camera.visible", "valid: gripper"),
        ("gripper.colour", "valid: arm, opening"),
        ("gripper.arm ~ 0.1", "unknown operator"),
        ("gripper.arm <", "cannot parse"),
        ("gripper.arm < high", "needs a number"),
        ("not gripper.arm < 0.1", "bare field"),
        # comparisons that could only be false, or fail, are refused
        ("gripper.arm < none", "needs a number"),
        ("internal.target_color > 2", "hold names"),
        ("internal.target_color == 2", "hold names"),
        ("gripper.opening == wide", "hold numbers"),
        ("target.visible != true", "hold numbers"),
    ],
)
def test_bad_predicates_say_what_is_valid(text, mentions):
    with pytest.raises(PredicateError, match=mentions):
        parse_condition(text)


def test_conditions_combine_with_and():
    cond = parse_condition("gripper.object_present and gripper.opening <= 0.72")
    assert cond(Inputs(gripper=grip(1.0, 0.7, True)))
    assert not cond(Inputs(gripper=grip(1.0, 0.8, True)))
    assert not cond(Inputs(gripper=grip(1.0, 0.7, False)))
    assert parse_condition("not target.visible")(Inputs())
    assert parse_condition("internal.target_color != red")(Inputs())
