"""The console on a whole lockstep run (nad run --console) and on a recording (nad replay)."""

from __future__ import annotations

import re
import time

import pytest

from nad.bus_schemas import UNSTAMPED, OrgState
from nad.services.organization.network import load_network
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.runtime import BusSettings, Node
from tests.console.live import SHOWN_JS, BusWatch, browser, needs_chromium
from tests.helpers.procs import REPO, bus_env, free_port, router_args, wait_listening
from tests.helpers.waits import wait_until

pytestmark = [needs_chromium, pytest.mark.timeout(120), pytest.mark.usefixtures("nothing_beside")]
NET = load_network(DEFAULT_NETWORK)
LAG_S = 2.0  # s the page may lag the bus (1 s failed on a loaded host: 12 steps behind)


def test_nad_run_with_console_in_lockstep(procs, tmp_path):
    web, port = free_port(), free_port()
    # the browser first: a lockstep run takes a few seconds, less than a browser takes to start
    with browser() as b:
        page = b.new_page(viewport={"width": 1280, "height": 800})
        run = procs.nad(
            "run",
            "run",
            "--scenario",
            "task1a",
            "--no-plots",
            "--console",
            str(web),
            "--port",
            str(port),
            "--out",
            str(tmp_path / "run"),
        )
        wait_listening(port, timeout_s=30)
        with BusWatch(port, NET.labels) as watch:
            wait_listening(web, timeout_s=30)
            page.goto(f"http://127.0.0.1:{web}/")
            page.wait_for_selector(
                "#network .neuron"
            )  # drawn by the page's script once it has the network
            assert page.locator("#network .neuron").count() == 106
            folder = page.evaluate(
                "async () => (await (await fetch('/calibration')).json()).folder"
            )
            assert folder == str(
                (tmp_path / "run" / "calibration").resolve()
            )  # under the run folder
            # lockstep runs at ~100 steps/s here; the page keeps up and sees the goal reached. The run
            # may be nearly over by the time the page is up, so only a few comparisons are guaranteed.
            reached, samples = "#goal-status li[data-goal=deliver][data-state=reached]", 0
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and page.locator(reached).count() == 0:
                step, now = page.evaluate(SHOWN_JS)["step"], time.monotonic()
                # what the bus had LAG_S ago (how fresh the page is, is bench/bench_console.py's to
                # measure; the bound here only has to hold on a loaded shared host)
                behind = watch.step_at(now - LAG_S)
                if step is not None and behind is not None:
                    assert step >= behind, (
                        f"the page shows step {step}, the bus had {behind} {LAG_S} s ago"
                    )
                    samples += 1
                time.sleep(0.05)
            page.wait_for_selector(reached, timeout=1000)
            assert samples >= 2, "the page was compared with the bus fewer than twice"
            assert page.evaluate(SHOWN_JS)["step"] > 100
    assert run.wait(timeout=60) == 0, procs.output("run")
    assert re.search(rf"console: http://127\.0\.0\.1:{web}/", procs.errors("run"))
    assert "goal deliver reached" in procs.output("run")


def test_replay_shows_the_recording_with_goal_controls_disabled(procs):
    port, web = free_port(), free_port()
    procs.python("router", *router_args(port))
    wait_listening(port)
    env = bus_env(port)
    procs.service("console", "--port", str(web), "--scenario", "task1a", env=env)
    wait_listening(web, timeout_s=20)
    with browser() as b:
        page = b.new_page(viewport={"width": 1280, "height": 800})
        page.goto(f"http://127.0.0.1:{web}/")
        page.wait_for_selector("#network .neuron")
        procs.nad(
            "replay",
            "replay",
            str(REPO / "tests/data/task1a.mcap"),
            "--rate",
            "3",
            "--delay",
            "0.2",
            env=env,
        )
        wait_until(lambda: page.inner_text("#mode") == "REPLAY", 20, "the page in replay mode")
        assert (
            page.locator("#set-goal").is_disabled() and page.locator("#cancel-goal").is_disabled()
        )
        assert "goal controls are disabled" in page.inner_text("#goal-note")
        seqs = {page.get_attribute("#camera", "data-seq")}
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:
            seqs.add(page.get_attribute("#camera", "data-seq"))
            time.sleep(0.1)
        assert len(seqs) >= 3, "the recorded camera does not play"
        page.wait_for_selector(
            "#goal-status li[data-goal=deliver][data-state=reached]", timeout=20_000
        )
        view = page.evaluate(SHOWN_JS)
        assert view["states"]["iDelivered"] == "excited"


def _publish_foreign_states(node, page) -> None:
    """org/state of another network (the Khepera one's size, then the page's size with another
    hash): the page says each."""
    pub = node.publisher("org/state", source="organization")
    for step in range(30):  # the Khepera network's states on the tiny page
        pub.publish(
            OrgState(header=UNSTAMPED, step=step, u=[0.1] * 106, m=[0.0] * 106, network="0" * 64)
        )
        time.sleep(0.02)
    wait_until(
        lambda: "org/state has 106 neurons" in page.inner_text("#banners"),
        5,
        "the network-mismatch banner",
    )
    for step in range(30, 40):
        pub.publish(
            OrgState(
                header=UNSTAMPED,
                step=step,
                u=[0.1, -0.5, -0.5, -0.5],
                m=[0.0, 0.2, 0.0, 0.0],
                network="0" * 64,
            )
        )
        time.sleep(0.02)
    wait_until(
        lambda: "from network 000000000000" in page.inner_text("#banners"),
        5,
        "the network-hash banner",
    )


def test_any_network_file_and_a_foreign_org_state(procs):
    net = REPO / "tests/data/networks/tiny.toml"
    port, web = free_port(), free_port()
    procs.python("router", *router_args(port))
    wait_listening(port)
    procs.service(
        "console",
        "--port",
        str(web),
        "--network",
        str(net),
        env=bus_env(port),
    )
    wait_listening(web, timeout_s=20)
    with (
        browser() as b,
        Node(
            "fake-org", settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)), alive=False
        ) as node,
    ):
        page = b.new_page(viewport={"width": 1280, "height": 800})
        page.goto(f"http://127.0.0.1:{web}/")
        page.wait_for_selector("#network .neuron")
        assert page.locator("#network .neuron").count() == 4
        assert page.locator("#goal-select option").all_inner_texts() == ["finish"]
        assert page.inner_text("#network-name") == "network tiny (4 neurons)"
        _publish_foreign_states(node, page)
        states = page.evaluate(SHOWN_JS)["states"]
        assert states == {
            "see": "excited",
            "go": "motivated",
            "done": "inactive",
            "iDone": "inactive",
        }


def test_only_the_consoles_own_page_may_connect(procs):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    port, web = free_port(), free_port()
    procs.python("router", *router_args(port))
    wait_listening(port)
    procs.service("console", "--port", str(web), env=bus_env(port))
    wait_listening(web, timeout_s=20)
    url = f"ws://127.0.0.1:{web}/ws"
    with pytest.raises(InvalidStatus) as refused:
        connect(url, origin="http://elsewhere.example", open_timeout=5)
    assert refused.value.response.status_code == 403
    with connect(url, origin=f"http://127.0.0.1:{web}", open_timeout=5) as ws:
        assert '"type":"hello"' in ws.recv(timeout=5)
