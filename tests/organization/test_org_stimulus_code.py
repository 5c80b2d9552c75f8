"""The stimulus rules compiled into one function give what the rules mean, bit for bit."""

import traceback

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.bus_schemas import Detection, Detections, GripperState, Header, MotionState, Proximity
from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.network import load_network
from nad.services.organization.stimuli import (
    FIELDS,
    NAME_SOURCES,
    OPS,
    Inputs,
    StimulusRule,
    interpreted,
    parse_condition,
)
from nad.services.organization.stimulus_code import StimulusMap

HDR = Header(stamp=0, seq=0, source="t")
COLORS = ["red", "green", "blue", "lightgreen", "lightblue", "any"]
# thresholds the rules use, their neighbours, the edges and "unknown" (-1)
NUMBERS = [-1.0, -0.0, 0.0, 0.05, 0.1, 0.5, 0.72, 0.9, 0.95, 1.0, 3.0, 800.0]
numbers = st.sampled_from(NUMBERS) | st.floats(-2, 2, allow_nan=False)


def _detection():
    return st.builds(
        Detection,
        color=st.sampled_from(COLORS[:-1]),
        kind=st.sampled_from(["object", "ground"]),
        visible=st.booleans(),
        angle=numbers,
        distance=numbers,
        area=st.sampled_from([0.0, 0.1, 0.3]),  # ties: the first of the largest is taken
        bottom_row=st.integers(-1, 3),
        at_bottom=st.booleans(),
    )


def _inputs():
    flags = st.booleans()
    return st.builds(
        Inputs,
        gripper=st.none()
        | st.builds(
            GripperState, header=st.just(HDR), arm=numbers, opening=numbers, object_present=flags
        ),
        detections=st.none()
        | st.builds(
            Detections,
            header=st.just(HDR),
            image_stamp=st.just(0),
            detections=st.lists(_detection(), max_size=6),
        ),
        motion=st.none()
        | st.builds(
            MotionState,
            header=st.just(HDR),
            **{name: numbers for name in FIELDS["motion"] if not name.endswith("reached")},
            target_reached=flags,
            ground_reached=flags,
        ),
        proximity=st.none()
        | st.builds(
            Proximity,
            header=st.just(HDR),
            values=st.lists(st.integers(0, 1023), max_size=8),
            angles=st.just([]),
        ),
        target_color=st.none() | st.sampled_from(COLORS),
        ground_color=st.none() | st.sampled_from(COLORS),
    )


@st.composite
def _atom(draw) -> str:
    """Any valid atom of the language."""
    source = draw(st.sampled_from(list(FIELDS)))
    name = draw(st.sampled_from(FIELDS[source]))
    form = draw(st.sampled_from(["bare", "not", "compare", "none"]))
    if form == "bare":
        return f"{source}.{name}"
    if form == "not":
        return f"not {source}.{name}"
    if form == "none":
        return f"{source}.{name} {draw(st.sampled_from(['==', '!=']))} none"
    if source in NAME_SOURCES:
        return (
            f"{source}.{name} {draw(st.sampled_from(['==', '!=']))} {draw(st.sampled_from(COLORS))}"
        )
    op = draw(st.sampled_from(list(OPS)))
    return f"{source}.{name} {op} {draw(st.sampled_from(NUMBERS[:-1] + ['1e3', 'inf', '-inf', 'nan']))}"


# finite (the network file's check): a NaN's sign after an addition differs between CPython's
# specialised and generic float additions, so it could not be compared bit for bit
AMPLITUDES = [0.0, -0.0, 0.3, 0.75, -0.35, 1e-300, 5e-324, -1e300]


@st.composite
def _rules(draw, n: int = 6) -> list[StimulusRule]:
    conditions = st.lists(
        st.lists(_atom(), min_size=1, max_size=3).map(" and ".join), min_size=1, max_size=3
    )
    always = st.just(["always"])
    return [
        StimulusRule(
            neuron=draw(st.integers(0, n - 1)),
            conditions=[parse_condition(text) for text in draw(conditions | always)],
            require_all=draw(st.booleans()),
            amplitude=draw(st.sampled_from(AMPLITUDES)),
            otherwise=draw(st.sampled_from(AMPLITUDES)),
        )
        for _ in range(draw(st.integers(0, 10)))
    ]


def _bits(values: list[float]) -> bytes:
    """The values' bytes: -0.0 differs from 0.0, a NaN equals itself."""
    return np.array(values, dtype=float).tobytes()


@settings(max_examples=300, deadline=None)
@given(rules=_rules(), inputs=st.lists(_inputs(), min_size=1, max_size=4))
def test_compiled_rules_give_what_the_rules_mean(rules, inputs):
    smap = StimulusMap(rules, 6)
    for inp in inputs:
        out = np.full(6, np.nan)  # every value is written, the neurons without rules too
        smap.apply(inp, out)
        assert out.tobytes() == _bits(interpreted(rules, 6, inp)), smap.source


@settings(max_examples=300, deadline=None)
@given(inputs=_inputs())
def test_the_shipped_network_compiled_gives_what_its_rules_mean(inputs):
    net = load_network(DEFAULT_NETWORK)
    out = np.full(net.n, np.nan)
    net.stimulus_map.apply(inputs, out)
    assert out.tobytes() == _bits(interpreted(net.stimuli, net.n, inputs))


def test_the_network_compiles_its_rules_once():
    net = load_network(DEFAULT_NETWORK)
    assert load_network(DEFAULT_NETWORK).stimulus_map is net.stimulus_map
    assert "successCloseGripper: when_any gripper.opening < 0.1" in net.stimulus_map.source


def test_an_error_while_a_rule_is_evaluated_names_the_rule():
    net = load_network(DEFAULT_NETWORK)
    # an in-process message is not checked against its schema: a string where a number belongs
    bad = Inputs(gripper=GripperState(header=HDR, arm=0.5, opening="wide", object_present=False))
    with pytest.raises(TypeError) as info:
        net.stimulus_map.apply(bad, np.empty(net.n))
    line = traceback.extract_tb(info.value.__traceback__)[-1].line
    assert "handsTied: when gripper.opening < 0.1" in line


@pytest.mark.parametrize("brk", ["\n", "\r", "\r\n", "\u2028", "\x0c", "\x85"])
def test_a_label_with_a_line_break_stays_in_its_comment(brk):
    """A neuron's label is the network file's text, written into the function's comments: a
    line break in it must not end the comment and turn the rest into code."""
    planted = "import builtins; builtins.planted_by_label = 1"
    rules = [StimulusRule(0, [parse_condition("always")], True, 1.0)]
    smap = StimulusMap(rules, 2, labels=[f"x{brk}{planted}", "y"])
    out = np.full(2, np.nan)
    smap.apply(Inputs(), out)
    assert out.tolist() == [1.0, 0.0]
    assert not hasattr(__import__("builtins"), "planted_by_label")
    assert planted in smap.source and smap.source.count("\n") == _lines_without_labels()


def _lines_without_labels() -> int:
    rules = [StimulusRule(0, [parse_condition("always")], True, 1.0)]
    return StimulusMap(rules, 2, labels=["x", "y"]).source.count("\n")


@settings(max_examples=500, deadline=None)
@given(inputs=_inputs())
def test_one_pass_finds_the_detections_each_kind_finds_alone(inputs):
    target, ground = inputs.subject_detections()
    assert target is inputs.detection("object")
    assert ground is inputs.detection("ground")


def test_a_function_reading_both_subjects_passes_over_the_detections_once():
    source = load_network(DEFAULT_NETWORK).stimulus_map.source
    assert "inputs.subject_detections()" in source and "inputs.detection(" not in source
    rules = [StimulusRule(0, [parse_condition("target.visible")], True, 1.0)]
    one = StimulusMap(rules, 1).source
    assert 'inputs.detection("object")' in one and "subject_detections" not in one
