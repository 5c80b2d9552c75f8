"""nad eval's pool forks its workers from a fork server that imported what a run needs."""

import importlib
import multiprocessing
from pathlib import Path

import pytest

from nad.tools.evaluation import batch, pool


@pytest.mark.parametrize("name", pool.WORKER_MODULES)
def test_every_preloaded_module_imports(name):
    # the fork server skips a module that fails to import: each worker would then import it
    assert importlib.import_module(name).__name__ == name


def test_the_pool_forks_from_a_fork_server_where_there_is_one():
    ctx = pool.pool_context()
    expected = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    assert ctx.get_start_method() == expected


def test_a_pool_gives_the_results_of_running_in_process():
    scenario = batch.expand_scenarios([str(Path(__file__).parents[2] / "bench" / "arenas")])[0]
    jobs = [batch.Job(scenario, "deliver", {}, None, 180.0)] * 2
    pooled, alone = batch.run_jobs(jobs, workers=2), batch.run_jobs(jobs[:1], workers=1)
    for result in pooled:
        assert (result.outcome, result.trajectory, result.bricks) == (
            alone[0].outcome,
            alone[0].trajectory,
            alone[0].bricks,
        )
