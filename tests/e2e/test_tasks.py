"""The paper's four tasks end to end: separate processes over a loopback router, in lockstep.

Each test runs ``nad run`` as a user would and checks its summary (``--summary-json``: the
sequence, the goals, the outcome), the ground truth in the recording and the human report. Wall time per task is printed (``pytest -s`` shows it).
Each task runs once for the session (``lockstep_run``, tests/helpers/runs.py; two at a time but
2A): the recording test reads task 1A's run, the determinism test compares task 2A's with a
second one, and tests/evaluation/test_inprocess_equivalence.py compares task 2A's with an
in-process run.
"""

from __future__ import annotations

import json
import re
import subprocess
import time
from pathlib import Path

import jsonschema
import msgspec
import pytest

from nad.bus_schemas import CameraImage, decode
from nad.services.recorder.clock import clock_of
from nad.services.recorder.reader import open_recording
from tests.helpers.procs import REPO, nad
from tests.helpers.runs import DELIVER_1A, TASKS, task_args

COMPARED_RUNS = True  # task 2A's runs are compared (determinism, in-process equivalence): after every other module, alone (tests/conftest.py)
COLOURS = {"green": "Green", "blue": "Blue", "lightblue": "Lightblue", "lightyellow": "Lightyellow"}


PUSH_SIDE_VIEW = (
    "--scenario",
    str(REPO / "tests" / "data" / "scenarios" / "push_side_view.toml"),
    "--goal",
    "push",
    "--object",
    "blue",
    "--ground",
    "lightyellow",
    "--timeout",
    "120",
    "--no-plots",
)


def queue_ahead(runs, items) -> None:
    """The module's lockstep runs that are judged by themselves, queued at the session's start
    in the tests' order (tests/conftest.py, tests/helpers/runs.py). Task 2A's runs as well are
    compared message by message (determinism, in-process equivalence): they run alone."""
    names = {item.name for item in items}
    for item in items:
        if hasattr(item, "callspec") and item.callspec.params["task"] != "2A":
            runs.ahead(*task_args(item.callspec.params["task"]))
    if "test_run_recording_is_complete_and_foxglove_readable" in names:
        runs.ahead(*task_args("1A"))
    if "test_push_when_the_ground_is_first_seen_at_the_edge_of_the_view" in names:
        runs.ahead(*PUSH_SIDE_VIEW)


@pytest.fixture(scope="module")
def task_run(lockstep_run):
    """``task_run(task)``: (the completed ``nad run``, its wall time, its output directory), each
    task run once for the session and shared by the tests that read it."""

    def get(task: str) -> tuple[subprocess.CompletedProcess, float, Path]:
        run = lockstep_run(*task_args(task))
        return run.proc, run.wall_s, run.out

    return get


def _summary(out) -> dict:
    return json.loads((out / "summary.json").read_text())


def _onsets(out) -> list[str]:
    return [e["label"] for e in _summary(out)["robots"][0]["sequence"] if e["event"] == "on"]


def _first(onsets: list[str], label: str) -> int:
    assert label in onsets, f"{label} never switched on: {onsets}"
    return onsets.index(label)


def _assert_order(onsets: list[str], labels: list[str]) -> None:
    positions = [_first(onsets, label) for label in labels]
    assert positions == sorted(positions), list(zip(labels, positions, strict=True))


def _truth(out) -> list[dict]:
    import msgspec

    from nad.bus_schemas import SimTruth, decode

    def full(obj):  # every field, also those left out of the JSON at their default
        if isinstance(obj, msgspec.Struct):
            return {f: full(getattr(obj, f)) for f in obj.__struct_fields__}
        return [full(o) for o in obj] if isinstance(obj, list) else obj

    return [
        full(decode(SimTruth, m.payload))
        for m in open_recording(out / "run.mcap")
        if m.key.endswith("sim/truth")
    ]


@pytest.mark.parametrize("task", list(TASKS))
def test_task_reaches_its_goal_in_the_papers_order(task, task_run):
    scenario, goal, obj, ground = TASKS[task]
    r, wall, tmp_path = task_run(task)
    print(f"\ntask {task}: wall time {wall:.1f} s")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert f"goal {goal} reached" in r.stdout  # the human report says it too
    summary = _summary(tmp_path)
    assert summary["exit_code"] == 0 and summary["restarts"] == []
    (robot,) = summary["robots"]
    assert robot["ok"] and robot["outcome"]["truth_agrees"]
    assert [(g["goal"], g["end"]) for g in robot["goals"]] == [(goal, "reached")]
    assert re.findall(r"^\s*[\d.]+\s+\d+\s+on\s+\d+\s+(\w+)$", r.stdout, flags=re.M) == _onsets(
        tmp_path
    )
    onsets = _onsets(tmp_path)
    colours = [f"determine{COLOURS[obj]}Target", f"determine{COLOURS[ground]}Ground"]
    approach = ["doArmUp", "searchTarget", "approachTarget", "encloseTarget"]
    if goal == "deliver":
        tail = [
            "closeGripper",
            "secureTarget",
            "searchGround",
            "approachGround",
            "dropTarget",
            "openGripper",
            "freeArm",
        ]
        assert "pursueGround" in onsets and "pursueTarget" in onsets
    else:
        tail = ["searchGround", "approachGround"]
        for never in (
            "closeGripper",
            "openGripper",
            "secureTarget",
            "dropTarget",
            "freeArm",
            "pursueGround",
        ):
            assert never not in onsets, never
    for c in colours:
        assert _first(onsets, c) < _first(onsets, "doArmUp")
    if task == "1B":  # set the red brick down and open the gripper first
        _assert_order(onsets, ["doArmDown", "doHandsSpread", "doArmUp"])
        # The green brick starts out of view: exploration turns the robot until it is seen.
        _assert_order(onsets, ["searchTarget", "exploreTarget", "approachTarget"])
    _assert_order(onsets, approach + tail)

    _check_bricks(_truth(tmp_path), task, goal, obj, ground)


def _check_bricks(truth: list, task: str, goal: str, obj: str, ground: str) -> None:
    """The ground truth: the target on the goal ground, released; the distractors unmoved."""
    first, final = truth[0], truth[-1]
    # Distractors are ignored: every brick of another colour stays where it was (1B's red brick,
    # which starts in the gripper, is set down near the start).
    start = {b["name"]: b["pose"] for b in first["bricks"]}
    for b in final["bricks"]:
        if b["color"] != obj and not (task == "1B" and b["color"] == "red"):
            moved = (
                (b["pose"]["x"] - start[b["name"]]["x"]) ** 2
                + (b["pose"]["y"] - start[b["name"]]["y"]) ** 2
            ) ** 0.5
            assert moved < 0.01, (b["name"], moved)
    target = [b for b in final["bricks"] if b["color"] == obj]
    assert any(b["patch"] == ground and not b["grasped"] for b in target), final["bricks"]
    if goal == "push":  # the gripper never closes: its opening never falls
        openings = [t["opening"] for t in truth]
        assert min(openings) >= openings[0] - 1e-9
        assert all(t["grasped"] is None for t in truth)


def _recorded_body(schema, channel, message, validated: set[str]) -> dict | None:
    """A recorded bus message's body, its channel's encoding and schema checked (each channel's
    first message validated against it); None for a derived Foxglove channel (tests/foxglove)."""
    from nad import bus_schemas
    from nad.services.recorder.channels import unwrap

    if channel.topic.startswith("foxglove/"):
        assert schema is not None and schema.encoding == channel.message_encoding == "protobuf"
        return None
    assert schema is not None
    if channel.topic.endswith("/camera/image"):  # msgpack on the bus, in a ros1 wrapper
        assert (channel.message_encoding, schema.encoding) == ("ros1", "ros1msg")
        body = msgspec.to_builtins(decode(CameraImage, unwrap(message.data)))
        json_schema = bus_schemas.json_schema(CameraImage)
    else:
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        body = json.loads(message.data)
        json_schema = json.loads(schema.data)
    assert json_schema["type"] == "object"
    if channel.topic not in validated:
        jsonschema.validate(body, json_schema)
        validated.add(channel.topic)
    return body


def test_run_recording_is_complete_and_foxglove_readable(task_run):
    """Channel per key, a JSON Schema per channel, counts equal to what each publisher sent, no gaps."""
    from mcap.reader import make_reader

    from nad.services.recorder.reader import info

    r, _, tmp_path = task_run("1A")
    assert r.returncode == 0, r.stdout[-2000:]
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        last_seq: dict[str, int] = {}
        counts: dict[str, int] = {}
        validated: set[str] = set()
        for schema, channel, message in reader.iter_messages():
            body = _recorded_body(schema, channel, message, validated)
            if body is None:
                continue
            header = body["header"]
            if channel.topic.endswith("/log"):
                # A line stamped on the wall clock (the router's start-up, when the recorder is
                # up in time to hear it) is written at the file's sim time: one clock per file.
                wall_line = (
                    clock_of(header["stamp"]) == "wall" and clock_of(message.log_time) == "sim"
                )
                assert message.log_time == header["stamp"] or wall_line
                continue  # a service's first lines may come before the recorder subscribed
            assert message.log_time == header["stamp"]
            last_seq[channel.topic] = header["seq"]
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    topics = {c.topic for c in summary.channels.values()}
    assert len(topics) == len(summary.channels)  # one channel per key
    assert {
        "nad/khepera/camera/image",
        "nad/khepera/org/state",
        "nad/clock",
        "nad/khepera/cmd/wheels",
        "nad/khepera/log",
        "foxglove/scene",
        "foxglove/tf",
        "foxglove/camera_image",
    } <= topics
    for topic, n in counts.items():
        assert n == last_seq[topic] + 1, topic  # every message each publisher sent (seq from 0)
    assert info(tmp_path / "run.mcap").loss.lost == 0


def test_push_when_the_ground_is_first_seen_at_the_edge_of_the_view(lockstep_run):
    r = lockstep_run(*PUSH_SIDE_VIEW).proc
    assert r.returncode == 0, r.stdout[-3000:]
    assert "push: yes, blue inside lightyellow" in r.stdout


def test_run_refuses_a_scenario_where_the_robot_starts_inside_an_obstacle(tmp_path):
    shipped = (REPO / "sim" / "scenarios" / "task1a.toml").read_text()
    bad = tmp_path / "overlap.toml"
    bad.write_text(
        re.sub(r"\[robot\]\nx = [\d.]+\ny = [\d.]+", "[robot]\nx = 0.45\ny = 0.86", shipped)
    )
    t0 = time.monotonic()
    r = nad("run", "--scenario", str(bad), *DELIVER_1A, "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "overlaps obstacle 'bar'" in r.stderr
    assert time.monotonic() - t0 < 20  # refused before any service started
    assert not (tmp_path / "o").exists()


def test_run_needs_a_goal_for_a_scenario_of_ones_own(tmp_path):
    own = tmp_path / "mine.toml"
    text = (
        (REPO / "sim" / "scenarios" / "task1a.toml")
        .read_text()
        .replace('name = "task1a"', 'name = "mine"')
    )
    task = text[text.index("[task]") :]
    own.write_text(text.replace(task[: task.index("\n\n") + 2], ""))  # a scenario naming no goal
    r = nad("run", "--scenario", str(own), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "--goal is needed" in r.stderr


def test_run_of_an_unknown_scenario_says_so_before_anything_else(tmp_path):
    r = nad("run", "--scenario", "task9")
    assert r.returncode == 2 and "cannot read scenario" in r.stderr and "task1a" in r.stderr


def test_two_lockstep_runs_are_identical(task_run, lockstep_run):
    """The whole system in lockstep, separate processes and all, computes the same run twice
    (the session's run of task 2A and a second one, each alone)."""
    runs = []
    first, _, first_out = task_run("2A")
    second = lockstep_run.alone(*task_args("2A"))
    for r, out in ((first, first_out), (second.proc, second.out)):
        assert r.returncode == 0, r.stdout[-2000:]
        runs.append(
            [
                (m.key, json.loads(m.payload))
                for m in open_recording(out / "run.mcap")
                if m.key.endswith(("sim/truth", "org/behaviors", "cmd/wheels"))
            ]
        )
    strip = [
        [
            (
                k,
                {f: v for f, v in body.items() if f != "header"}
                | {"stamp": body["header"]["stamp"]},
            )
            for k, body in run
        ]
        for run in runs
    ]
    # nad run stops the clock a few ticks after the goal settled, on the wall clock: the tick in
    # flight then may or may not reach the recording. Every tick before the last one both hold
    # must be the same.
    last = min(max(body["stamp"] for _k, body in run) for run in strip)
    strip = [[(k, body) for k, body in run if body["stamp"] < last] for run in strip]
    assert len(strip[0]) > 600
    assert sorted(strip[0], key=lambda x: (x[1]["stamp"], x[0])) == sorted(
        strip[1], key=lambda x: (x[1]["stamp"], x[0])
    )
