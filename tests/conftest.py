from __future__ import annotations

import gc
import os
import re
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir

from tests.helpers.procs import ProcessGroup, bus_env, free_port, router_args, wait_listening
from tests.helpers.runs import SharedRuns

# In CI the property tests run the same examples every time (a red build is then reproducible);
# on a developer's machine they explore new ones. Hypothesis keeps its files (failing examples
# for the next run, caches) in the user's cache instead of .hypothesis/ in the working directory:
# tests write nothing into the checkout.
set_hypothesis_home_dir(
    Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "nad" / "hypothesis"
)
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def procs(tmp_path):
    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def router(procs):
    """A router of the test's own on a free loopback port; yields the port."""
    port = free_port()
    procs.python("router", *router_args(port))
    wait_listening(port)
    return port


@pytest.fixture
def bus(router, monkeypatch):
    """Point this process's nodes (and children started with procs) at the test router."""
    for k, v in bus_env(router).items():
        monkeypatch.setenv(k, v)
    return router


_SHARED: list[SharedRuns] = []


@pytest.fixture(scope="session", autouse=True)
def _shared_runs(request, tmp_path_factory):
    """The session's :class:`SharedRuns`. At the start every test module that defines
    ``queue_ahead(runs, items)`` queues the runs its selected tests will read (tests/helpers/runs.py):
    they go on beside the tests before them."""
    runs = SharedRuns(tmp_path_factory)
    _SHARED.append(runs)
    try:
        modules: dict = {}
        for item in request.session.items:
            module = getattr(item, "module", None)
            if module is not None:
                modules.setdefault(module, []).append(item)
        for module, items in modules.items():
            if hasattr(module, "queue_ahead"):
                module.queue_ahead(runs, items)
        yield runs
    finally:
        _SHARED.remove(runs)
        runs.close()


@pytest.fixture(scope="session")
def lockstep_run(_shared_runs):
    """``lockstep_run(*args)``: one ``nad run`` per argument list for the whole session (see
    tests/helpers/runs.py): the tests that read the same lockstep run share it."""
    return _shared_runs


@pytest.fixture(scope="session")
def jobs(_shared_runs):
    """The same :class:`SharedRuns`, for a test that reads a job of its own started ahead (a wheel
    build, ...) and runs no whole system (``lockstep_run`` marks a test e2e)."""
    return _shared_runs


@pytest.fixture(scope="module")
def nothing_beside():
    """No run started ahead (tests/helpers/runs.py) runs beside this module's tests: for those that
    load on the host disturbs (a browser following a live page, a flood, runs compared); a job
    one of them waits for still runs."""
    if not _SHARED:
        yield
        return
    with _SHARED[0].background.exclusive():
        yield


# ---- markers: unit, bus, e2e, browser --------------------------------------------------------------
# Every test gets one, from where it is and what it uses (a test may also name its own):
# ``pytest -m unit`` is the fast set (no bus, no processes), ``-m "not e2e and not browser"`` skips
# the whole-system runs and the browser.
MARKERS = {
    "unit": "pure code: no bus, no processes, no browser (the fast set)",
    "bus": "opens Zenoh sessions or starts processes on loopback (a router of its own)",
    "e2e": "runs the whole system to a goal (nad run, compose command lines, nad eval, or in one "
    "process as nad eval does)",
    "browser": "drives Debian's chromium through Playwright",
}
_BUS_SIGNS = (
    "ProcessGroup",
    "subprocess",
    "Node(",
    "zenoh.open",
    "import zenoh",
    "procs",
    "secure_dir",
)
_BUS_FIXTURES = {"procs", "router", "bus", "secure", "sessions"}
_source_cache: dict[str, str] = {}


def pytest_configure(config):
    for name, description in MARKERS.items():
        config.addinivalue_line("markers", f"{name}: {description}")


def _module_kind(path) -> str | None:
    """The kind a test gets from where it is and what its file's text uses (None: from its
    fixtures alone); a test that reads a lockstep run is e2e whatever its file."""
    if "e2e" in path.parts or path.name in (
        "test_secure_run.py",
        "test_eval_cli.py",
        "test_arenas.py",
    ):
        return "e2e"
    if "browser" in path.name or "playwright" in _source(path):
        return "browser"
    if any(s in _source(path) for s in _BUS_SIGNS):
        return "bus"
    return None


def _kind(item) -> str:
    fixtures = set(getattr(item, "fixturenames", ()))
    kind = _module_kind(item.path)
    if kind == "e2e" or "lockstep_run" in fixtures:
        return "e2e"
    if kind is None and _BUS_FIXTURES & fixtures:
        return "bus"
    return kind or "unit"


def pytest_ignore_collect(collection_path, config):
    """A test file none of whose tests the ``-m`` expression selects is not imported at all
    (importing and rewriting the bus, e2e and browser files was a fifth of ``-m unit``). Only
    what the file's path and text decide counts; an expression of any other form imports all."""
    expression = config.getoption("markexpr", "")
    path = Path(collection_path)
    if not expression or not (path.name.startswith("test_") and path.suffix == ".py"):
        return None
    kind = _module_kind(path)
    if kind is None or not re.fullmatch(r"[\w\s()]+", expression):
        return None
    kinds = {kind, "e2e"} if "lockstep_run" in _source(path) else {kind}
    kinds |= {name for name in MARKERS if f"mark.{name}" in _source(path)}
    if not any(_selects(expression, k) for k in kinds):
        return True
    return None


def _selects(expression: str, kind: str) -> bool:
    """Whether ``-m expression`` (names, and, or, not, parentheses) selects a test of ``kind``."""
    words = re.findall(r"\w+|[()]", expression)
    python = [w if w in ("and", "or", "not", "(", ")") else str(w == kind) for w in words]
    return bool(eval(" ".join(python), {"__builtins__": {}}))  # only True/False and operators


def _source(path) -> str:
    key = str(path)
    if key not in _source_cache:
        _source_cache[key] = path.read_text(encoding="utf-8")
    return _source_cache[key]


def pytest_collection_finish(session):
    # What the collection built (the imported libraries, the test modules, every item) lives for
    # the whole session; frozen out of the garbage collector's view, each full collection later
    # walks only what the tests make (it walked all of it before: seconds of the unit set).
    gc.freeze()


def pytest_collection_modifyitems(items):
    # Modules whose runs are compared message by message with others (COMPARED_RUNS) go last:
    # by then every run started ahead has been read, so none runs beside theirs and none is
    # waited for (tests/helpers/runs.py).
    items.sort(
        key=lambda item: bool(getattr(getattr(item, "module", None), "COMPARED_RUNS", False))
    )
    for item in items:
        if not any(item.get_closest_marker(name) for name in MARKERS):
            item.add_marker(getattr(pytest.mark, _kind(item)))
