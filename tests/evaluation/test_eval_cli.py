"""``nad eval`` as a user runs it: scenario lists, parallel jobs, the table, files, honesty."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nad.services.organization.core import DEFAULT_NETWORK
from nad.tools.evaluation.runner import run_one
from nad.tools.nad import main
from tests.helpers.runs import nad_command
from tests.helpers.waits import wait_until

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "tests" / "data" / "scenarios"


TWO_ARENAS = nad_command(
    "eval",
    "task2a",
    str(SCENARIOS / "target_walled_in.toml"),
    "--goal",
    "push",
    "--jobs",
    "2",
    "--out",
    "{out}/eval",
)
PROFILES = ("ideal", "webcam")


def _under(profile: str):
    return nad_command(
        "eval",
        "task2a",
        "--goal",
        "push",
        "--timeout",
        "60",
        "--no-plots",
        "--realism",
        profile,
        "--out",
        "{out}/" + profile,
    )


def queue_ahead(runs, items) -> None:
    """The evaluations judged by themselves (nad eval as a user runs it) queued at the session's
    start (tests/conftest.py)."""
    names = {item.name for item in items}
    if "test_eval_two_arenas_in_two_processes_writes_table_files_and_pictures" in names:
        runs.job(("eval", "two arenas"), TWO_ARENAS)
    if "test_eval_runs_every_arena_under_the_realism_profile" in names:
        for profile in PROFILES:
            runs.job(("eval", profile), _under(profile))


def test_eval_two_arenas_in_two_processes_writes_table_files_and_pictures(lockstep_run):
    r, folder = lockstep_run.result(("eval", "two arenas"), TWO_ARENAS)
    out, text = folder / "eval", r.stdout
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]  # no false success, no error
    assert "success (truth agrees)" in text and "reported failure" in text
    rows = list(csv.DictReader((out / "results.csv").read_text().splitlines()))
    assert [r["outcome"] for r in rows] == ["success", "failed"]  # in the order given
    assert "made no progress" in rows[1]["reason"]
    doc = json.loads((out / "results.json").read_text())
    assert doc["counts"]["success"] == 1 and doc["counts"]["failed"] == 1
    assert doc["counts"]["false_success"] == 0 and doc["success_rate"] == 0.5
    # the throughput printed and kept: per minute of wall time, per core, CPU s per arena
    speed, cores = doc["throughput"], min(2, os.cpu_count() or 1)
    assert speed["cores"] == cores and speed["cpu_seconds_per_arena"] > 0
    per_minute = 60 * 2 / doc["wall_time"]
    assert abs(speed["arenas_per_minute"] - per_minute) < 1e-6 * per_minute
    assert abs(speed["arenas_per_minute_per_core"] - per_minute / cores) < 1e-6 * per_minute
    assert f"{per_minute:.0f} arenas/min ({per_minute / cores:.0f} per core)" in text
    assert all(float(r["cpu_time"]) > 0 for r in rows)
    assert (out / "time_to_goal.png").stat().st_size > 1000
    assert (out / "failed_runs.png").stat().st_size > 1000


def test_jobs_default_to_one_process_per_core_and_never_more_than_runs(monkeypatch):
    from nad.tools.evaluation.cli import processes_for

    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert processes_for(0, 100) == 8  # the default: every core
    assert processes_for(0, 3) == 3 and processes_for(0, 1) == 1  # one run: this process
    assert processes_for(2, 100) == 2 and processes_for(16, 100) == 16  # as asked
    monkeypatch.setattr(os, "cpu_count", lambda: None)  # unknown: one
    assert processes_for(0, 100) == 1


def test_a_false_success_is_counted_and_fails_the_evaluation(tmp_path, capsys):
    # A network whose push success fires at once: the organization claims the goal, the ground
    # truth does not agree, and nad eval says so instead of counting a success.
    text = Path(DEFAULT_NETWORK).read_text()
    rule = 'neuron = "successApproachGround"\nwhen = "motion.ground_reached and gripper.object_present"'
    assert rule in text
    cheat = tmp_path / "cheat.toml"
    cheat.write_text(
        text.replace(rule, 'neuron = "successApproachGround"\nwhen = "always"').replace(
            "and = { approachGround = 0.25 }\nor = { avoidObstaclesGround = 0.15 }",
            "self = 0.75\nand = { approachGround = 0.25 }",
            0,
        )
    )
    rc = main(
        [
            "eval",
            "task2a",
            "--goal",
            "push",
            "--network",
            str(cheat),
            "--out",
            str(tmp_path / "e"),
            "--no-plots",
            "--timeout",
            "60",
        ]
    )
    out = capsys.readouterr().out
    rows = list(csv.DictReader((tmp_path / "e" / "results.csv").read_text().splitlines()))
    assert rows[0]["outcome"] == "false_success" and rows[0]["said"] == "reached"
    assert rc == 1 and "false success                  1" in out


def test_eval_runs_every_arena_under_the_realism_profile(lockstep_run):
    """--realism reaches each run: the webcam world's run differs from the ideal one's, and
    results.json names the profile."""
    times = {}
    for profile in PROFILES:
        r, folder = lockstep_run.result(("eval", profile), _under(profile))
        assert r.returncode in (0, 1), r.stderr[-2000:]
        doc = json.loads((folder / profile / "results.json").read_text())
        assert doc["realism"] == profile
        times[profile] = doc["runs"][0]["sim_time"]
    assert times["ideal"] != times["webcam"]


def test_random_arenas_are_generated_into_the_output_folder(tmp_path):
    out = tmp_path / "r"
    rc = main(
        [
            "eval",
            "random:2",
            "--seed",
            "3",
            "--goal",
            "pick",
            "--timeout",
            "20",
            "--no-plots",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    assert sorted(p.name for p in (out / "arenas").glob("*.toml")) == [
        "gen-3-0000.toml",
        "gen-3-0001.toml",
    ]
    assert len(list(csv.DictReader((out / "results.csv").read_text().splitlines()))) == 2


@pytest.mark.parametrize(
    "argv, says",
    [
        (["eval", "task1a", "--goal", "fly"], "unknown goal 'fly'"),
        (["eval", "no/such.toml", "--goal", "push"], "is no scenario file"),
        (["eval", "random:0", "--goal", "push"], "random:N with N >= 1"),
        (["eval", "task1a", "--goal", "push", "--jobs", "-1"], "--jobs must be >= 0"),
        (["eval", "task1a", "--goal", "push", "--min-success", "2"], "--min-success"),
        (["eval", "task1a", "--goal", "push", "--realism", "webcma"], "--realism: "),
    ],
)
def test_bad_arguments_get_a_clear_error(argv, says, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert says in capsys.readouterr().err


def _loopback_cluster(distributed, **workers):
    """A Dask cluster in this process on a free loopback port, no dashboard; ``workers``: how
    many workers (and threads) it starts."""
    return distributed.LocalCluster(
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
        **workers,
    )


@pytest.mark.timeout(120)
def test_eval_on_a_local_dask_cluster_over_loopback(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with _loopback_cluster(distributed, n_workers=1, threads_per_worker=1) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        rc = main(
            [
                "eval",
                "task2a",
                "--goal",
                "push",
                "--scheduler",
                address,
                "--no-plots",
                "--out",
                str(tmp_path / "d"),
            ]
        )
    assert rc == 0
    assert f"on {address}" in capsys.readouterr().err
    rows = list(csv.DictReader((tmp_path / "d" / "results.csv").read_text().splitlines()))
    assert rows[0]["outcome"] == "success"


def _eval_on_a_worker_in(elsewhere: Path, distributed):
    """nad eval (push, random:2 and mine.toml, net.toml) on a local Dask cluster whose one worker
    runs in ``elsewhere``; its exit code."""
    with _loopback_cluster(distributed, n_workers=0) as cluster:
        address = cluster.scheduler_address
        worker = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--no-nanny",
            ],
            cwd=elsewhere,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            with distributed.Client(address, timeout=10) as client:
                client.wait_for_workers(1, timeout=60)
                assert list(client.run(os.getcwd).values()) == [str(elsewhere)]
            rc = main(
                [
                    "eval",
                    "random:2",
                    "mine.toml",
                    "--goal",
                    "push",
                    "--network",
                    "net.toml",
                    "--scheduler",
                    address,
                    "--no-plots",
                    "--out",
                    "dask",
                    "--timeout",
                    "60",
                ]
            )
        finally:
            worker.terminate()
            worker.wait(timeout=30)
    return rc


@pytest.mark.timeout(180)
def test_eval_on_dask_workers_that_share_no_files_with_the_submitter(tmp_path, monkeypatch, capsys):
    """The worker runs in a folder of its own, with none of the submitter's files: its arenas
    (random:N, written here only), a scenario and a network given by relative paths. Each job
    carries their contents; the results are those of the same runs in this process."""
    distributed = pytest.importorskip("distributed")
    here, elsewhere = tmp_path / "submitter", tmp_path / "worker"
    here.mkdir()
    elsewhere.mkdir()
    monkeypatch.chdir(here)
    (here / "mine.toml").write_text((REPO / "sim" / "scenarios" / "task2a.toml").read_text())
    (here / "net.toml").write_text(
        (REPO / "services" / "organization" / "networks" / "khepera.toml").read_text()
    )
    rc = _eval_on_a_worker_in(elsewhere, distributed)
    assert rc in (0, 1), capsys.readouterr().err[-2000:]
    rows = list(csv.DictReader((here / "dask" / "results.csv").read_text().splitlines()))
    assert [r["scenario"] for r in rows][-1] == "mine.toml" and len(rows) == 3
    assert not any(r["outcome"] == "error" for r in rows), [r["reason"] for r in rows]
    local = run_one("mine.toml", "push", network="net.toml", timeout=60)
    assert (rows[-1]["outcome"], float(rows[-1]["sim_time"])) == (local.outcome, local.sim_time)
    assert not list(elsewhere.glob("**/*.toml"))  # the worker's folder got none of the files


@pytest.mark.timeout(120)
def test_ctrl_c_ends_the_evaluation_soon_and_keeps_the_runs_that_ended(procs, tmp_path):
    # SIGINT to nad eval alone (as `kill -INT`; a terminal's Ctrl-C reaches its workers too):
    # the runs not started are dropped, those under way end, and the table holds those done
    arenas = sorted((Path(__file__).parents[2] / "bench" / "arenas").glob("*.toml"))[:12]
    out = tmp_path / "e"
    p = procs.nad(
        "eval",
        "eval",
        *map(str, arenas),
        "--goal",
        "deliver",
        "--jobs",
        "2",
        "--no-plots",
        "--out",
        str(out),
    )
    wait_until(lambda: "2/12" in procs.errors("eval"), 60, "two runs ended")
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    assert p.wait(timeout=30) == 130
    assert time.monotonic() - t0 < 10  # not after the other runs: they were dropped
    rows = list(csv.DictReader((out / "results.csv").read_text().splitlines()))
    doc = json.loads((out / "results.json").read_text())
    assert 2 <= len(rows) < 12 and doc["runs_asked"] == 12 and doc["complete"] is False
    assert all(r["outcome"] == "success" for r in rows)
    assert f"interrupted after {len(rows)} of 12 runs" in procs.errors("eval")
