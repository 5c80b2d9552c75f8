"""The shipped Foxglove layout names only channels and fields that recordings have."""

from __future__ import annotations

import json
import re
from pathlib import Path

import nad.services.foxglove  # noqa: F401 (loads the subpackage)
from nad import services
from nad.bus_schemas import TOPICS
from nad.services.foxglove.derive import TOPICS as DERIVED
from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.network import load_network

LAYOUT = Path(services.foxglove.__file__).with_name("layout.json")


def test_layout_panels_use_recorded_channels():
    layout = json.loads(LAYOUT.read_text())
    channels = {t.key() for t in TOPICS} | set(DERIVED)
    text = json.dumps(layout)
    named = set(re.findall(r'\\"([a-z_/]+)\\"\.', text))  # quoted topics in message paths
    cfg = layout["configById"]
    named |= {
        cfg["Image!camera"]["imageMode"]["imageTopic"],
        cfg["RosOut!log"]["topicToRender"],
        cfg["Image!camera"]["imageMode"]["calibrationTopic"],
        *cfg["3D!scene"]["topics"],
        *cfg["Image!camera"]["imageMode"]["annotations"],
    }
    assert named and named <= channels, named - channels
    motors = set(load_network(DEFAULT_NETWORK).of_category("motor"))
    plotted = {int(m) for m in re.findall(r"\.u\[(\d+)\]", text)}
    assert plotted == motors
    ids = set(re.findall(r'"([A-Za-z0-9]+![a-z_]+)"', json.dumps(layout["layout"])))
    assert ids == set(cfg)


def test_panel_titles_use_the_keys_the_apps_read():
    # Foxglove reads foxglovePanelTitle, Lichtblick lichtblickPanelTitle; a plain "title" is ignored
    cfg = json.loads(LAYOUT.read_text())["configById"]
    titled = {pid: c for pid, c in cfg.items() if "foxglovePanelTitle" in c}
    assert {"Plot!motor_u", "Plot!wheels"} <= set(titled), sorted(titled)
    for pid, c in cfg.items():
        assert "title" not in c, pid
        assert c.get("foxglovePanelTitle") == c.get("lichtblickPanelTitle"), pid
