"""A goal changed in the middle of a sequence ends in the new goal, in the whole system.

Deliver is set at start; once the robot is raising the grasped brick (secureTarget), the user
asks for push instead. The reset leaves the arm on its way up and the brick in the gripper; the
new sequence must start from there and still push the brick into the yellow ground.
"""

from __future__ import annotations

import signal
import time

from nad.bus_schemas import GoalRequest
from nad.services.runtime import Node
from nad.tools.evaluation.core_replay import first_difference, load_streams, replay_organization

LOCKSTEP = "--lockstep"


def _start_services(procs, recording):
    """Recorder and the lockstep organization (delivering blue to lightyellow), vision and
    motion; the recorder's process."""
    recorder = procs.service("recorder", "-o", str(recording), "--no-progress")
    procs.service(
        "organization",
        LOCKSTEP,
        "--goal",
        "deliver",
        "--goal-param",
        "object=blue",
        "--goal-param",
        "ground=lightyellow",
    )
    procs.service("vision", LOCKSTEP)
    procs.service("motion", LOCKSTEP)
    return recorder


def test_goal_changed_mid_sequence_ends_in_the_new_goal(bus, procs, tmp_path):
    recording = tmp_path / "change.mcap"
    recorder = _start_services(procs, recording)
    statuses, truth, changed, securing = [], [], [], []
    with Node("console") as node:

        def on_behaviors(msg, _key):
            securing[:] = [any(a.label == "secureTarget" for a in msg.active)]

        def on_truth(msg, _key):
            truth.append(msg)
            # Change the goal with the grasped brick half-way up: neither arm percept holds.
            if not changed and securing == [True] and 0.3 < msg.arm < 0.7:
                changed.append(msg.arm)
                reply = node.request(
                    "org/goal",
                    GoalRequest(
                        action="set",
                        goal="push",
                        params={"object": "blue", "ground": "lightyellow"},
                    ),
                )
                assert reply.accepted, reply.message

        node.subscribe("org/behaviors", on_behaviors)
        node.subscribe("org/goal/status", lambda m, _k: statuses.append(m))
        node.subscribe("sim/truth", on_truth)
        node.announce()
        procs.service(
            "sim",
            "--scenario",
            "task2b",
            LOCKSTEP,
            "--duration",
            "120",
            "--wait-for",
            "organization,vision,motion,recorder,console",
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(
            s.goal == "push" and s.state == "reached" for s in statuses
        ):
            node.poll(0.05)
        node.poll(0.5)
    assert changed, "the arm was never half-way up while securing the brick"
    states = [(s.goal, s.state) for s in statuses]
    assert ("deliver", "cancelled") in states and ("push", "reached") in states, states
    final = truth[-1]
    blue = next(b for b in final.bricks if b.color == "blue")
    assert blue.patch == "lightyellow" and not blue.grasped
    # The recording replays exactly, goal change included.
    recorder.send_signal(signal.SIGTERM)
    assert recorder.wait(timeout=30) == 0
    assert first_difference(replay_organization(load_streams(recording))) is None
