"""Goal scripts in ``nad run``: scheduled changes land at the same step every lockstep run, the
summary names every goal and how it ended, and the exit code follows the last goal."""

from __future__ import annotations

import json
import subprocess

from nad.services.recorder.reader import open_recording
from tests.helpers.procs import REPO, nad

COMPARED_RUNS = (
    True  # two deliver-then-push runs compared: after every other module, alone (tests/conftest.py)
)
DELIVER_THEN_PUSH = REPO / "services" / "organization" / "scripts" / "deliver-then-push.toml"


CANCEL = "[[goal]]\nat_time = 2.25\ncancel = true\n"
THEN_PUSH = '[[goal]]\nset = "push"\nparams = { object = "blue", ground = "lightyellow" }\n'


def _script(runs, text: str) -> str:
    path = runs.folder("script") / "script.toml"
    path.write_text(text)
    return str(path)


_ARGS: dict[str, tuple[str, ...]] = {}  # test name -> its run's arguments, once per session


_SCRIPTED = {"cancel": ("task1a", CANCEL), "then_push": ("task2a", THEN_PUSH)}  # scenario, script


def _args_of(runs, name: str) -> tuple[str, ...]:
    """The run's arguments: ``--goal deliver`` on the scenario, then the goal script."""
    if name not in _ARGS:
        scenario, script = _SCRIPTED[name]
        _ARGS[name] = (
            *("--timeout", "120", "--no-plots", "--scenario", scenario, "--goal", "deliver"),
            *("--goals", _script(runs, script)),
        )
    return _ARGS[name]


def queue_ahead(runs, items) -> None:
    """The runs judged by themselves queued at the session's start (tests/conftest.py); the two
    deliver-then-push runs are compared with each other and run alone."""
    names = {item.name for item in items}
    for name, test in (
        ("cancel", "test_a_scripted_cancel_ends_the_run_promptly_as_cancelled"),
        ("then_push", "test_a_goal_given_with_a_script_is_set_first_and_the_script_follows"),
    ):
        if test in names:
            runs.ahead(*_args_of(runs, name))


def _run(out, *args: str) -> subprocess.CompletedProcess:
    return nad("run", "--out", str(out), "--timeout", "120", "--no-plots", *args, timeout=300)


def _streams(recording) -> list[tuple[str, int, dict]]:
    keep = ("org/goal/status", "org/behaviors", "sim/truth", "cmd/wheels")
    rows = []
    for m in open_recording(recording):
        if m.key.endswith(keep):
            body = json.loads(m.payload)
            rows.append((m.key, body.pop("header")["stamp"], body))
    return sorted(rows, key=lambda r: (r[1], r[0]))


def test_deliver_then_push_after_the_grasp_pushes_blue_into_lightyellow_twice_alike(
    tmp_path, nothing_beside
):
    runs = []
    for name in ("a", "b"):
        r = _run(tmp_path / name, "--scenario", "task2a", "--goals", str(DELIVER_THEN_PUSH))
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
        runs.append(r.stdout)
    out = runs[0]
    goals = out.split("\ngoals\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert "deliver(ground=lightyellow, object=blue)" in goals[1] and "replaced at step" in goals[1]
    assert "push(ground=lightyellow, object=blue)" in goals[2] and "reached at step" in goals[2]
    switch = int(goals[2].split()[0])
    assert goals[1].split("replaced at step ")[1].startswith(f"{switch} ")
    assert "push: yes, blue inside lightyellow" in out
    assert "\ngoal push reached at step" in out
    statuses = [
        (b["goal"], b["state"], b["step"])
        for k, _, b in _streams(tmp_path / "a" / "run.mcap")
        if k.endswith("org/goal/status")
    ]
    assert statuses[:3] == [
        ("deliver", "active", 0),
        ("deliver", "cancelled", switch),
        ("push", "active", switch),
    ]
    assert ("push", "reached") in [(g, s) for g, s, _ in statuses]
    # the switch came right after closeGripper went on, and at the same step both times
    sequence = out.split("behavioral sequence (motor neurons)\n", 1)[1]
    on_close = [
        int(line.split()[1])
        for line in sequence.splitlines()
        if line.endswith(" on    78  closeGripper")
    ]
    assert on_close and on_close[0] == switch
    # every tick before the last one both recorded (the tick in flight when nad run stops the
    # clock may or may not reach the recording)
    a, b = _streams(tmp_path / "a" / "run.mcap"), _streams(tmp_path / "b" / "run.mcap")
    last = min(a[-1][1], b[-1][1])
    assert [r for r in a if r[1] < last] == [r for r in b if r[1] < last]
    assert (
        runs[0].split("\ngoals\n")[1].split("\nwall time")[0]
        == runs[1].split("\ngoals\n")[1].split("\nwall time")[0]
    )
    assert (
        "handler errors); lockstep ticks that waited in vain\n  recorder      0 / 0 / 0 / 0; 0\n"
        in out
    )
    assert "recorder: recorded" in out and "total: missing 0" in out


def test_a_scripted_cancel_ends_the_run_promptly_as_cancelled(lockstep_run):
    r = lockstep_run(*_args_of(lockstep_run, "cancel")).proc
    assert r.returncode == 1, r.stdout[-3000:]
    assert "cancelled at step 50: the run ended with no goal" in r.stdout
    assert (
        "deliver(ground=lightblue, object=green)" in r.stdout
        and "cancelled at step 50 (2.25 s)" in r.stdout
    )
    ticks = int(r.stdout.split(" ticks = ")[0].rsplit(maxsplit=1)[1])
    assert ticks < 50 + 20  # promptly: no settling, no timeout


def test_a_bad_goal_script_is_refused_naming_the_field_before_anything_starts(tmp_path):
    script = tmp_path / "bad.toml"
    script.write_text(
        '[[goal]]\nset = "push"\nparams = { object = "blue", ground = "lightyellow" }\n'
        '[[goal]]\non = "closeGriper"\ncancel = true\n'
    )
    r = _run(tmp_path / "run", "--goals", str(script))
    assert r.returncode == 2
    assert "goal[2].on: no neuron 'closeGriper'; did you mean closeGripper" in r.stderr
    assert not (tmp_path / "run").exists()


def test_a_goal_given_with_a_script_is_set_first_and_the_script_follows(lockstep_run):
    r = lockstep_run(*_args_of(lockstep_run, "then_push")).proc
    assert r.returncode == 0, r.stdout[-3000:]
    goals = r.stdout.split("\ngoals\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert (
        goals[1].split()[:3] == ["0", "0.00", "deliver(ground=lightyellow,"]
        and "replaced at step 1 " in goals[1]
    )
    assert goals[2].split()[:2] == ["1", "0.04"] and "reached" in goals[2]
