"""The console in a real browser (Debian's chromium) on a live simulated run of task 1A.

One system for the module, started by hand as a user would: router, console, organization,
vision and motion, then the simulator at twice real time once the page is open. The tests run
in order: the page follows the network through task 1A, goals are set from the page, and the
page survives a service restart and a router restart.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from nad.bus_schemas import GoalRequest
from nad.services.organization.core import OrganizationCore
from nad.services.organization.network import load_network
from nad.services.organization.node import DEFAULT_NETWORK
from tests.console.live import SHOWN_JS, BusWatch, browser, needs_chromium, stop_process
from tests.helpers.procs import REPO, ProcessGroup, bus_env, free_port, router_args, wait_listening
from tests.helpers.runs import GOAL_1A
from tests.helpers.waits import wait_until

pytestmark = [needs_chromium, pytest.mark.timeout(150), pytest.mark.usefixtures("nothing_beside")]

NET = load_network(DEFAULT_NETWORK)
WATCHED = ("default", "determineGreenTarget", "doArmUp", "iDelivered")
# The README's picture: taken by this test into docs/ when it is missing or when
# NAD_UPDATE_SCREENSHOT=1 (so that test runs do not keep rewriting a committed file).
SCREENSHOT = REPO / "docs" / "console.png"
UPDATE = os.environ.get("NAD_UPDATE_SCREENSHOT") == "1" or not SCREENSHOT.exists()
ORG = ("-m", "nad.services.organization", "--sim-time")


@dataclass
class System:
    """A running system for the browser tests: its processes, ports, environment and bus watch."""

    procs: ProcessGroup
    port: int
    web: int
    env: dict[str, str]
    watch: BusWatch

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.web}/"

    def start(self, name: str, *args: str):
        return self.procs.python(name, *args, env=self.env)

    def get(self, name: str):
        return next(p for n, p in reversed(self.procs.procs) if n == name)


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    procs = ProcessGroup(tmp_path_factory.mktemp("console-live"))
    port, web = free_port(), free_port()
    try:
        procs.python("router", *router_args(port))
        wait_listening(port)
        env = bus_env(port)
        procs.service(
            "console",
            "--port",
            str(web),
            "--scenario",
            "task1a",
            env=env,
        )
        procs.python("organization", *ORG, *GOAL_1A, env=env)
        procs.service("vision", "--sim-time", env=env)
        procs.service("motion", "--sim-time", env=env)
        wait_listening(
            web, timeout_s=30
        )  # four services importing at once on a loaded host: > 10 s once
        with BusWatch(port, NET.labels) as watch:
            yield System(procs, port, web, env, watch)
    finally:
        procs.stop_all()


@pytest.fixture(scope="module")
def page(system):
    with browser() as b:
        pg = b.new_page(viewport={"width": 1440, "height": 900})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(system.url)
        yield pg
        assert not errors, errors


# Records every state change the page draws for the given labels (in window.recorded).
RECORD_JS = """labels => {
  window.recorded = {};
  for (const label of labels) {
    const g = document.querySelector(`#network .neuron[data-label=${label}]`);
    window.recorded[label] = [g.dataset.state];
    new MutationObserver(() => window.recorded[label].push(g.dataset.state))
      .observe(g, {attributes: true, attributeFilter: ['data-state']});
  }
}"""


def shown(page) -> dict:
    return page.evaluate(SHOWN_JS)


FOLLOW_S = 3.0  # s the page may lag the bus before the test calls it stuck


def test_page_follows_the_network_through_task_1a(system, page, tmp_path):
    picture = SCREENSHOT if UPDATE else tmp_path / "console.png"
    page.wait_for_selector("#network .neuron")  # drawn by the page's script once it has the network
    assert page.locator("#network .neuron").count() == 106
    options = page.locator("#goal-select option").evaluate_all("els => els.map(e => e.value)")
    assert sorted(options) == sorted(NET.goals)
    wait_until(
        lambda: "organization" in page.inner_text("#services"), 20, "organization listed as alive"
    )
    page.evaluate(RECORD_JS, list(WATCHED))
    system.start(
        "sim",
        "-m",
        "nad.services.sim",
        "--scenario",
        "task1a",
        "--rate",
        "2",
        "--duration",
        "300",
        "--wait-for",
        "organization,vision,motion,console",
    )
    watch, seen = system.watch, {label: set() for label in WATCHED}
    wait_until(lambda: watch.latest is not None, 30, "the first org/state")
    camera_seqs, checks, screenshot, overlays = set(), 0, False, 0
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        newest = watch.latest[0]
        view = _page_at_newest(page, watch, newest)
        checks += 1
        for label in WATCHED:
            seen[label].add(view["states"][label])
        camera_seqs.add(page.get_attribute("#camera", "data-seq"))
        overlays = max(overlays, page.locator("#camera-overlay rect").count())
        delivered = view["states"]["iDelivered"] == "excited"
        # the picture mid-task, at the grasp (a half-second window at --rate 2 a loaded host's
        # polling can miss: then at the delivery)
        if not screenshot and ("encloseTarget" in page.inner_text("#active") or delivered):
            picture.parent.mkdir(exist_ok=True)
            page.screenshot(path=str(picture))
            screenshot = True
        if delivered:
            break
        time.sleep(0.15)
    assert "excited" in seen["iDelivered"], "the goal was not reached on the page"
    _check_what_the_page_drew(page, seen, checks, camera_seqs, overlays)
    # vision's selection fields beside the network: the green target's field got its plot
    wait_until(
        lambda: page.locator('#fields figure[data-color="green"] canvas').count() == 1,
        5,
        "the green selection field plotted",
    )
    assert "green:" in page.inner_text("#fields")
    assert screenshot and picture.stat().st_size > 50_000
    wait_until(
        lambda: page.locator("#goal-status li[data-state=reached]").count() == 1,
        3,
        "the reached goal in the page's org/goal/status",
    )


def _page_at_newest(page, watch, newest: int) -> dict:
    """What the page shows once it has caught up with step ``newest``, checked against org/state."""
    t0 = time.monotonic()
    # The page catches up with the newest state (how fast is bench/bench_console.py's to
    # measure; the bound here only has to hold on a loaded shared host).
    view = wait_until(
        lambda n=newest: (v := shown(page))["step"] is not None and v["step"] >= n and v,
        FOLLOW_S,
        f"the page showing step {newest} (the newest org/state)",
        period_s=0.02,
    )
    assert time.monotonic() - t0 <= FOLLOW_S
    step = view["step"]
    expected = wait_until(lambda s=step: watch.states_at(s), FOLLOW_S, f"org/state {step}")
    assert view["states"] == expected, f"step {view['step']}: page and org/state differ"
    return view


def _check_what_the_page_drew(
    page, seen: dict, checks: int, camera_seqs: set, overlays: int
) -> None:
    """Every state the page drew changed as the network's did; the camera image updated, with
    detections drawn on it."""
    shown_states = page.evaluate("() => window.recorded")
    # Every state the page drew, not only the samples, for the neurons that stay on long enough
    # to be drawn however loaded the machine: default is on for ~14 steps (0.3 s at --rate 2)
    # right at the start, which a page that skips stale states may rightly never draw.
    for label in ("doArmUp", "iDelivered"):
        assert len(set(shown_states[label]) | seen[label]) >= 2, (
            f"{label} shown only as {shown_states[label]} ({checks} checks: {seen[label]})"
        )
    # doArmUp is excited for about a second; determineGreenTarget only for ~5 steps (0.1 s at
    # --rate 2), which a page that skips stale states may rightly never draw.
    assert "excited" in shown_states["doArmUp"]
    assert len(camera_seqs - {"-1"}) >= 5, "the camera image did not update"
    assert page.evaluate("document.querySelector('#camera').naturalWidth") == 160
    assert overlays >= 1, "no detection drawn on the camera image"


def test_goals_from_the_page(system, page):
    watch = system.watch
    page.select_option("#goal-select", "push")
    page.select_option("#param-object", "blue")
    page.select_option("#param-ground", "lightyellow")
    page.click("#set-goal")
    wait_until(
        lambda: page.get_attribute("#goal-reply", "data-accepted") == "true", 5, "push accepted"
    )
    status = wait_until(
        lambda: next((s for s in watch.statuses if s.goal == "push" and s.state == "active"), None),
        5,
        "org/goal/status: push active",
    )
    assert status.params == {"object": "blue", "ground": "lightyellow"}
    page.wait_for_selector("#goal-status li[data-goal=push][data-state=active]", timeout=3000)
    # the sequence was reset and starts again: the push goal's first behavior runs after it
    wait_until(
        lambda: page.evaluate(
            f"""() => nadConsole.data.behaviors.intervals.some(
               b => b.label === 'determineBlueTarget' && b.start >= {status.step})"""
        ),
        10,
        "determineBlueTarget started after the reset",
    )

    page.evaluate("""() => { const s = document.querySelector('#param-object');
                             s.add(new Option('purple', 'purple')); s.value = 'purple'; }""")
    page.click("#set-goal")
    wait_until(
        lambda: page.get_attribute("#goal-reply", "data-accepted") == "false", 5, "purple rejected"
    )
    expected = OrganizationCore.from_file().request(
        GoalRequest(action="set", goal="push", params={"object": "purple", "ground": "lightyellow"})
    )
    assert page.inner_text("#goal-reply") == f"rejected: {expected.message}"

    page.click("#cancel-goal")
    wait_until(
        lambda: page.get_attribute("#goal-reply", "data-accepted") == "true", 5, "cancel accepted"
    )
    motor = [i for i, c in enumerate(NET.categories) if c == "motor"]

    def at_rest():
        view = shown(page)
        return all(view["states"][NET.labels[i]] == "inactive" for i in motor) and view

    view = wait_until(at_rest, 5, "every motor neuron at rest on the page after cancel")
    assert view["step"] > status.step
    assert all(watch.latest[2][i] <= 0 for i in motor), "a motor neuron is on after cancel"
    wait_until(
        lambda: page.inner_text("#active").strip() == "no motor neuron is on",
        2,
        "the active-behaviors panel empty after cancel",
    )


def banner(page) -> str:
    return page.inner_text("#banners")


def advancing(page, timeout_s: float, what: str) -> None:
    first = shown(page)["step"]
    wait_until(lambda: shown(page)["step"] not in (None, first), timeout_s, what)


def test_page_survives_bad_input_and_restarts(system, page):
    # nonsense from a page and on the bus is dropped, nothing stops
    page.evaluate("() => { nadConsole.ws.send('junk'); nadConsole.ws.send('{\"type\": 3}'); }")
    system.watch.node.session.put("nad/khepera/org/state", b"{not an org state")
    advancing(page, 5, "states after bad input")
    wait_until(
        lambda: "dropped 1" in page.inner_text("#bus-line"), 5, "the dropped message counted"
    )

    stop_process(system.get("organization"))
    wait_until(
        lambda: "service organization is gone" in banner(page), 5, "organization-gone banner"
    )
    assert page.locator("#set-goal").is_disabled()
    system.start("organization-2", *ORG)
    wait_until(
        lambda: "organization" not in banner(page), 30, "the banner cleared after the restart"
    )
    advancing(page, 10, "states from the restarted organization")
    assert not page.locator("#set-goal").is_disabled()

    stop_process(system.get("router"))
    wait_until(lambda: "bus unreachable" in banner(page), 5, "bus-unreachable banner")
    system.procs.python("router-2", *router_args(system.port))
    wait_listening(system.port)
    wait_until(lambda: banner(page) == "", 20, "every banner cleared after the router restart")
    advancing(page, 10, "states after the router restart")

    stop_process(system.get("console"))
    wait_until(lambda: "console server unreachable" in banner(page), 5, "console-gone banner")
    system.start(
        "console-2", "-m", "nad.services.console", "--port", str(system.web), "--scenario", "task1a"
    )
    wait_until(lambda: banner(page) == "", 30, "the page reconnected to the restarted console")
    advancing(page, 10, "states through the restarted console")
    assert page.locator("#network .neuron").count() == 106


def test_screenshot_is_in_docs():
    assert Path(SCREENSHOT).exists()


def test_neuron_details_on_hover_and_coupling_toggles(system, page):
    page.hover("#network .neuron[data-label=doArmUp] circle:not(.ring)")
    tip = page.inner_text("#tooltip")
    for text in ("75 doArmUp", "motor", "u = ", "m = ", "and handsSpread 0.25"):
        assert text in tip, tip
    page.mouse.move(1, 1)
    n_gamma = int(NET.gamma.nnz)
    assert page.locator("#network-edges .edge.gamma").count() == n_gamma
    page.uncheck("#coupling-toggles input[data-kind=gamma]")
    assert page.locator("#network-edges .edge.gamma.hidden-kind").count() == n_gamma
    assert page.locator("#network-edges .edge.A:not(.hidden-kind)").count() > 0
    page.check("#coupling-toggles input[data-kind=gamma]")
    assert page.locator("#network-edges .edge.hidden-kind").count() == 0
