"""The pure extraction behind the figures: on-periods, goal events, neuron history."""

from __future__ import annotations

import random

import pytest

import nad.bus_schemas as bus
from nad.tools.commands import recording_plots as rp
from tests.helpers.messages import goal_status
from tests.plots.plot_helpers import golden_messages

TICK_NS = 45_000_000


def behaviors(step: int, *active: tuple[int, str], stamp: int | None = None) -> bus.Behaviors:
    return bus.Behaviors(
        header=bus.Header(
            stamp=step * TICK_NS if stamp is None else stamp, seq=step, source="organization"
        ),
        step=step,
        active=[bus.ActiveBehavior(i, label, 0.2) for i, label in active],
    )


def flat(periods) -> list[float]:
    return [t for period in periods for t in period]


ARM_UP, OPEN, PURSUE = (75, "doArmUp"), (77, "openGripper"), (63, "pursueTarget")


def test_rows_are_the_neurons_ever_on_with_their_periods_in_seconds():
    msgs = [
        behaviors(0),
        behaviors(1, ARM_UP),
        behaviors(2, ARM_UP, PURSUE),
        behaviors(3, PURSUE),
        behaviors(4),
        behaviors(5, ARM_UP),
        behaviors(6),
    ]
    rows = rp.on_periods(msgs)
    assert [(r.index, r.label) for r in rows] == [(63, "pursueTarget"), (75, "doArmUp")]
    t = TICK_NS / 1e9
    pursue, arm_up = rows
    assert flat(pursue.periods) == pytest.approx([2 * t, 4 * t])
    assert flat(arm_up.periods) == pytest.approx([1 * t, 3 * t, 5 * t, 6 * t])
    assert arm_up.on_time == pytest.approx(3 * t)


def test_a_neuron_on_at_the_end_stays_on_for_one_more_tick_and_t0_shifts_times():
    t0 = 7_000_000_000
    msgs = [behaviors(k, OPEN, stamp=t0 + k * TICK_NS) for k in range(3)]
    (row,) = rp.on_periods(msgs, t0_ns=t0)
    assert flat(row.periods) == pytest.approx([0.0, 3 * TICK_NS / 1e9])


def test_message_order_does_not_matter():
    msgs = [behaviors(k, ARM_UP) if k % 3 else behaviors(k, OPEN) for k in range(12)]
    shuffled = msgs[:]
    random.Random(3).shuffle(shuffled)
    assert rp.on_periods(shuffled) == rp.on_periods(msgs)


def test_no_messages_or_no_active_neuron_gives_no_rows():
    assert rp.on_periods([]) == []
    assert rp.on_periods([behaviors(k) for k in range(5)]) == []


def test_golden_rows_are_exactly_the_motor_neurons_that_were_ever_active():
    msgs = golden_messages("org/behaviors")
    ever = {(a.index, a.label) for b in msgs for a in b.active}
    rows = rp.on_periods(msgs)
    assert [(r.index, r.label) for r in rows] == sorted(ever)
    ticks = sorted({b.header.stamp for b in msgs})
    tick = (ticks[-1] - ticks[0]) / (len(ticks) - 1) / 1e9
    for row in rows:  # each message a neuron is listed in contributes one tick of on-time
        listed = sum(any(a.index == row.index for a in b.active) for b in msgs)
        assert row.on_time == pytest.approx(listed * tick, rel=0.02), row.label


def test_goal_events_in_time_order_relative_to_t0():
    def status(state: str, step: int) -> bus.GoalStatus:
        return goal_status(state, step, stamp=1_000 + step * TICK_NS, seq=step)

    events = rp.goal_events([status("reached", 300), status("active", 0)], t0_ns=1_000)
    assert [(e.state, e.step) for e in events] == [("active", 0), ("reached", 300)]
    assert events[1].time == pytest.approx(300 * TICK_NS / 1e9)


def test_neuron_history_orders_by_step_and_leaves_out_other_lengths():
    def state(step: int, n: int) -> bus.OrgState:
        return bus.OrgState(
            header=bus.Header(stamp=step, seq=step, source="organization"),
            step=step,
            u=[step * 0.1] * n,
            m=[-step * 0.1] * n,
        )

    history = rp.neuron_history([state(3, 4), state(1, 4), state(2, 5), state(4, 4)])
    assert history is not None
    assert history.steps == [1, 3, 4] and history.skipped == 1
    assert history.u.shape == (3, 4) and history.u[:, 0] == pytest.approx([0.1, 0.3, 0.4])
    assert history.m[:, 0] == pytest.approx([-0.1, -0.3, -0.4])
    assert rp.neuron_history([]) is None


@pytest.mark.parametrize(
    ("scenario", "fallback", "label"),
    [
        ("task1a", "", "1A"),
        ("sim/scenarios/task2b.toml", "", "2B"),
        ("lab", "", "lab"),
        ("", "run7", "run7"),
        ("taskH1_distractor", "", "taskH1_distractor"),
    ],
)
def test_task_label_follows_the_paper_naming(scenario, fallback, label):
    assert rp.task_label(scenario, fallback) == label


def test_nad_run_names_a_custom_scenarios_figures_after_it(tmp_path):
    """They were once taskH1_DISTRACTOR_motivation.png; the paper's tasks keep task1A_..."""
    from nad.tools.launch.run_plots import write_run_pictures

    class Watch:
        states = [
            bus.OrgState(
                header=bus.Header(stamp=i, seq=i, source="org"),
                step=i,
                u=[0.1 * i, 0.0],
                m=[0.0, 0.2 * i],
            )
            for i in range(5)
        ]

    custom = write_run_pictures(tmp_path / "a", Watch, "/some/where/h1_distractor.toml")
    assert sorted(p.name for p in custom) == [
        "h1_distractor_activation.png",
        "h1_distractor_motivation.png",
    ]
    paper = write_run_pictures(tmp_path / "b", Watch, "task1a")
    assert sorted(p.name for p in paper) == ["task1A_activation.png", "task1A_motivation.png"]
