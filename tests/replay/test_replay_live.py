"""``nad replay --clock`` drives a live organization node under --sim-time through the recorded task."""

from __future__ import annotations

from pathlib import Path

from nad.services.runtime import Node
from nad.tools.evaluation.core_replay import load_streams
from tests.helpers.probe import poll_until_exit
from tests.helpers.runs import GOAL_1A

GOLDEN = Path(__file__).parents[1] / "data" / "task1a.mcap"


def test_live_organization_follows_a_replayed_run(bus, procs):
    recorded = [g for g in load_streams(GOLDEN)["org/goal/status"].values() if g.state == "reached"]
    statuses = []
    with Node("watch") as node:
        node.subscribe("org/goal/status", lambda m, _k: statuses.append(m))
        procs.service("organization", "--sim-time", *GOAL_1A)
        assert not node.wait_for(["organization"], 20)  # announced once it is wired
        # Its inputs and the clock come from the recording; its own recorded outputs stay out.
        replay = procs.nad(
            "replay",
            "replay",
            str(GOLDEN),
            "--rate",
            "4",
            "--clock",
            "--exclude",
            "nad/khepera/org/**",
            "--exclude",
            "nad/khepera/camera/**",
            "--no-progress",
        )
        assert poll_until_exit(node, replay, 60, 1.0) == 0
    reached = [s for s in statuses if s.state == "reached"]
    assert reached, [(s.goal, s.state) for s in statuses]
    # Not lockstep, so inputs may come a tick late; the goal is still reached at the recorded sim time.
    assert abs(reached[0].header.stamp - recorded[0].header.stamp) <= 20 * 45_000_000
