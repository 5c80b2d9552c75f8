"""Supervision: a dead process is started again with the same command line, a bounded number
of times; its log keeps every life and a death says how it happened."""

from __future__ import annotations

from nad.tools.launch.processes import Launcher, describe_exit
from nad.tools.launch.supervise import Supervisor
from tests.helpers.procs import REPO
from tests.helpers.waits import poll_until


def _wait_dead(launcher: Launcher, name: str) -> None:
    poll_until(lambda: launcher.services[name].proc.poll() is not None, 30)


def test_a_dying_process_is_restarted_with_its_arguments_until_the_bound(tmp_path, capsys):
    launcher = Launcher(tmp_path / "logs")
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    try:
        launcher.start("tool", "json.tool", str(broken))  # fails: exit code 1
        sup = Supervisor(launcher, {"tool": 2})
        for attempt in (1, 2):
            _wait_dead(launcher, "tool")
            assert sup.check(step=7) is None
            assert launcher.services["tool"].restarts == attempt
        _wait_dead(launcher, "tool")
        assert sup.check(step=9) == ("tool", 1)  # restarts used up: the run ends
        assert [r.attempt for r in sup.restarts] == [1, 2] and sup.restarts[0].how == "exit code 1"
        assert "restarted with the same command line (2 of 2)" in capsys.readouterr().err
        log = launcher.log_text("tool")
        assert (
            log.count("Expecting property name") == 3
            and log.count("--- restarted after exit code 1 ---") == 2
        )
        assert "Expecting property name" in launcher.log_tail("tool")
        assert not launcher.clean_exits("tool")
    finally:
        launcher.stop_all()


def test_a_process_that_refuses_its_arguments_is_not_restarted(tmp_path):
    launcher = Launcher(tmp_path / "logs")
    try:
        launcher.start("tool", "json.tool", str(tmp_path / "missing.json"))  # exit 2: a usage error
        sup = Supervisor(launcher, {"tool": 2})
        _wait_dead(launcher, "tool")
        assert (
            sup.check(step=3) == ("tool", 2) and sup.restarts == []
        )  # the same input: refused again
        assert launcher.services["tool"].restarts == 0
    finally:
        launcher.stop_all()


def test_a_death_by_signal_is_named_and_an_empty_log_said_to_be_empty(tmp_path):
    assert describe_exit(-9) == "killed by SIGKILL" and describe_exit(3) == "exit code 3"
    launcher = Launcher(tmp_path / "logs")
    launcher.log_dir.mkdir(parents=True)
    (launcher.log_dir / "vision.log").write_bytes(b"")
    assert launcher.log_tail("vision") == "(logs/vision.log is empty: it printed nothing)"


def test_stop_all_asks_a_stage_at_once_and_the_next_stage_after_it_ended(tmp_path):
    import os

    launcher = Launcher(
        tmp_path / "logs",
        env={"PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")},
    )
    files = {name: tmp_path / f"{name}.txt" for name in ("a", "b", "c")}
    try:
        for name, path in files.items():
            launcher.start(name, "tests.helpers.slow_exit", str(path), "0.4")
        # each has its SIGTERM handler once its file exists
        poll_until(lambda: all(p.exists() for p in files.values()), 30)
        launcher.stop_all([["a", "b"], ["c"]])
    finally:
        launcher.stop_all()
    times = {
        name: dict(line.split() for line in path.read_text().splitlines())
        for name, path in files.items()
    }
    got = {n: float(t["got"]) for n, t in times.items()}
    done = {n: float(t["exit"]) for n, t in times.items()}
    assert got["b"] < done["a"] and got["a"] < done["b"]  # a and b were asked together
    assert got["c"] >= max(done["a"], done["b"])  # c only after both had ended
    assert all(launcher.clean_exits(n) for n in files)


def test_stop_stages_stops_only_the_stages_it_names(tmp_path):
    import os

    launcher = Launcher(
        tmp_path / "logs",
        env={"PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")},
    )
    files = {name: tmp_path / f"{name}.txt" for name in ("clock", "recorder")}
    try:
        for name, path in files.items():
            launcher.start(name, "tests.helpers.slow_exit", str(path), "0.0")
        poll_until(lambda: all(p.exists() for p in files.values()), 30)
        launcher.stop_stages([["clock"]])
        assert launcher.services["clock"].proc.poll() is not None
        assert (
            launcher.services["recorder"].proc.poll() is None
        )  # still running: nad run stops it later
    finally:
        launcher.stop_all()
    assert all(launcher.clean_exits(n) for n in files)
