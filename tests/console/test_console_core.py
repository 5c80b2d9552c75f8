"""The console's pure parts: neuron states, the network description, frames and flow control."""

from __future__ import annotations

import asyncio
import base64
import json

import cv2
import numpy as np
import pytest
from msgspec.structs import replace

from nad.bus_schemas import (
    ActiveBehavior,
    Behaviors,
    BridgeStatus,
    CameraImage,
    CameraModel,
    Detection,
    Detections,
    GoalStatus,
    Header,
    Odometry,
    OrgState,
    Pose2D,
    SimTruth,
)
from nad.services.camera.core import camera_image
from nad.services.console.camera_view import jpeg_b64, overlay
from nad.services.console.core import ConsoleCore, Cursor
from nad.services.console.network_view import describe, load_description
from nad.services.console.server import ConsoleServer
from nad.services.console.states import classify, classify_all
from nad.services.organization.network import compile_network
from nad.services.organization.node import DEFAULT_NETWORK
from tests.helpers.messages import seen_target
from tests.helpers.networks import small_network


class Clock:
    """A settable clock for the console core (seconds)."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def hdr(seq: int = 0) -> Header:
    return Header(stamp=seq * 45_000_000, seq=seq, source="test")


def state(step: int, u, m, network: str = "") -> OrgState:
    return OrgState(header=hdr(step), step=step, u=list(u), m=list(m), network=network)


@pytest.fixture(scope="module")
def khepera():
    return load_description(DEFAULT_NETWORK)


def test_three_states_from_u_and_m():
    assert classify(0.1, -0.5) == "excited"
    assert classify(0.1, 0.3) == "excited"
    assert classify(-0.2, 0.3) == "motivated"
    assert classify(-0.2, -0.1) == "inactive"
    assert classify(0.0, 0.0) == "inactive"
    assert classify_all([0.2, -0.3, -0.3], [0.0, 0.1, -0.5]) == "emi"


def test_khepera_description_has_every_neuron_row_coupling_and_goal(khepera):
    net, d = khepera
    assert d["n"] == 106 and len(d["neurons"]) == 106
    assert d["rows"] == ["perception", "success", "inter", "motor", "intention"]
    by_label = {n["label"]: n for n in d["neurons"]}
    assert by_label["default"]["row"] == 0 and by_label["doArmUp"]["row"] == 3
    assert by_label["iDelivered"]["row"] == 4 and by_label["iDelivered"]["source"] > 0
    kinds = {c["kind"] for c in d["couplings"]}
    assert kinds == {"A", "H", "gamma", "M"}
    # row = receiver: doArmUp's AND input handsSpread is an edge handsSpread -> doArmUp
    assert {
        "from": net.index["handsSpread"],
        "to": net.index["doArmUp"],
        "kind": "A",
        "w": 0.25,
    } in d["couplings"]
    assert sorted(g["name"] for g in d["goals"]) == sorted(net.goals)
    deliver = next(g for g in d["goals"] if g["name"] == "deliver")
    assert [p["name"] for p in deliver["params"]] == ["object", "ground"]
    assert "lightblue" in deliver["params"][1]["values"]
    json.dumps(d)  # the page gets it as JSON


def test_any_network_file_is_described():
    d = describe(compile_network(small_network(), path="small.toml", sha256="abc"))
    # default and armUp perceive (row 0), raise is motor (3), raised success (1), iRaised intention (4)
    assert [n["row"] for n in d["neurons"]] == [0, 0, 3, 1, 4]
    assert [g["name"] for g in d["goals"]] == ["raise"] and d["goals"][0]["params"] == []
    assert {"from": 3, "to": 2, "kind": "gamma", "w": 0.5} in d["couplings"]  # inhibited_by


def test_frames_carry_only_news_and_always_the_newest_state(khepera):
    _, d = khepera
    core, cursor, n = ConsoleCore(d, clock=Clock()), Cursor(), d["n"]
    first = core.frame(cursor)
    assert set(first) == {"goal", "behaviors", "health"}  # nothing received yet: empty channels
    assert core.frame(cursor) is None
    for step in range(5):  # the page is busy: five states arrive between two frames
        core.on_state(state(step, [0.1 * (step == 4)] + [-0.5] * (n - 1), [-0.5] * n, d["sha256"]))
    frame = core.frame(cursor)
    assert list(frame) == ["state"]
    assert frame["state"]["step"] == 4 and frame["state"]["states"][0] == "e"
    assert cursor.skipped_states == 4 - 0 - 1 + 1  # states 0..3 were never shown


def test_gantt_intervals_and_goal_marks():
    core, cursor = ConsoleCore({"n": 0, "sha256": "", "path": "x"}, clock=Clock()), Cursor()

    def beh(step, *labels):
        core.on_behaviors(
            Behaviors(
                header=hdr(step),
                step=step,
                active=[ActiveBehavior(60 + ord(lbl[0]), lbl, 0.3) for lbl in labels],
            )
        )

    beh(1, "a")
    beh(2, "a", "b")
    beh(3, "b")
    core.on_goal_status(
        GoalStatus(header=hdr(3), goal="push", params={"object": "blue"}, state="active", step=3)
    )
    b = core.frame(cursor)["behaviors"]
    assert [(x["label"], x["start"], x["end"]) for x in b["intervals"]] == [
        ("a", 1, 3),
        ("b", 2, None),
    ]
    assert b["marks"] == [{"step": 3, "goal": "push", "state": "active"}]
    beh(0)  # steps went backwards: a new organization, a new sequence
    assert core.frame(cursor)["behaviors"]["intervals"] == []


def test_trail_is_sent_in_pieces_and_truth_wins_over_odometry():
    clock = Clock()
    core, cursor = ConsoleCore({"n": 0, "sha256": "", "path": "x"}, clock=clock), Cursor()
    for k in range(3):
        core.on_odometry(Odometry(header=hdr(k), left=0, right=0, x=0.01 * k, y=0.0, theta=0.0))
    w = core.frame(cursor)["world"]
    assert w["source"] == "odometry" and w["trail_start"] == 0 and len(w["trail"]) == 3
    core.on_odometry(Odometry(header=hdr(3), left=0, right=0, x=0.05, y=0.0, theta=0.0))
    w = core.frame(cursor)["world"]
    assert (w["trail_start"], w["trail"]) == (3, [(0.05, 0.0)])
    truth = SimTruth(
        header=hdr(4), tick=4, robot=Pose2D(0.2, 0.25, 0.0), arm=1.0, opening=1.0, bricks=[]
    )
    core.on_truth(truth)
    w = core.frame(cursor)["world"]
    assert w["source"] == "truth" and w["trail_start"] == 0 and w["trail"] == [(0.2, 0.25)]
    core.on_odometry(Odometry(header=hdr(5), left=0, right=0, x=0.3, y=0.0, theta=0.0))
    assert "world" not in (core.frame(cursor) or {})  # fresh truth: odometry is not drawn


def test_goal_control_live_replay_and_absent(khepera):
    _, d = khepera
    clock = Clock()
    core = ConsoleCore(d, clock=clock)
    assert core.goal_control() == (False, "no organization service is alive: goals cannot be set")
    core.on_state(state(0, [-0.5] * 106, [-0.5] * 106))
    enabled, reason = core.goal_control()
    assert not enabled and reason.startswith("replay")  # states without an organization
    core.on_alive("organization", "z1", True)
    assert core.goal_control() == (True, "")
    clock.t += 1
    core.on_alive("organization", "z1", False)  # the last states before it left are no replay
    assert core.goal_control()[1].startswith("no organization")
    clock.t += 1
    core.on_state(state(1, [-0.5] * 106, [-0.5] * 106))
    assert core.goal_control()[1].startswith("replay")
    assert ConsoleCore(d, replay=True).goal_control()[0] is False


def test_banners_name_the_bus_the_gone_service_the_bridge_and_a_foreign_network(khepera):
    _, d = khepera
    clock = Clock()
    core = ConsoleCore(d, endpoints=("tcp/127.0.0.1:7447",), clock=clock)
    core.on_bus(True)
    core.on_alive("motion", "z1", True)
    assert core.banners() == []
    clock.t += 5
    core.on_alive("motion", "z1", False)
    clock.t += 2
    assert core.banners() == [{"level": "warn", "text": "service motion is gone (for 2 s)"}]
    core.on_bus(False)
    texts = [b["text"] for b in core.banners()]
    assert texts == ["bus unreachable: no router at tcp/127.0.0.1:7447 for 0 s; reconnecting"]
    core.on_bus(True)
    core.on_bridge(
        BridgeStatus(header=hdr(), state="degraded", port="/dev/ttyUSB0", message="3 timeouts")
    )
    core.on_state(state(1, [0.0] * 106, [0.0] * 106, network="f" * 64))
    texts = " | ".join(b["text"] for b in core.banners())
    assert "bridge degraded on /dev/ttyUSB0: 3 timeouts" in texts
    assert "from network ffffffffffff" in texts
    core.on_state(state(2, [0.0] * 5, [0.0] * 5))
    assert "org/state has 5 neurons" in core.network_check()


def _image(w=16, h=12) -> CameraImage:
    px = np.zeros((h, w, 3), np.uint8)
    px[:, : w // 2] = (0, 0, 255)  # left half red (BGR)
    cam = CameraModel.from_fov(w, h, hfov=1.0, vfov=0.8, cam_height=0.06, tilt=0.5)
    return replace(camera_image(px, 0, cam, frame_id="cam"), header=hdr())


def test_camera_jpeg_and_detection_overlay():
    img = _image()
    decoded = cv2.imdecode(
        np.frombuffer(base64.b64decode(jpeg_b64(img)), np.uint8), cv2.IMREAD_COLOR
    )
    assert decoded.shape == (12, 16, 3) and decoded[6, 2, 2] > 200 and decoded[6, 13, 2] < 60
    short = CameraImage(
        **{**{f: getattr(img, f) for f in img.__struct_fields__}, "data": b"\0" * 10}
    )
    assert jpeg_b64(short) is None  # a frame whose data does not fit its size is not drawn
    det = Detections(
        header=hdr(),
        image_stamp=0,
        detections=[
            seen_target("red", distance=0.2, area=0.25, bottom_row=9),
            Detection(color="blue", kind="object", visible=False),
        ],
    )
    [red] = overlay(det, img)
    assert (
        red["x"] == pytest.approx(img.camera.cx) and red["bottom"] == 9 and red["role"] == "target"
    )
    assert red["size"] == pytest.approx((0.25 * 16 * 12) ** 0.5, abs=0.1)


def test_bad_page_messages_are_dropped_and_counted(khepera):
    _, d = khepera
    core = ConsoleCore(d, clock=Clock())
    sent: list[dict] = []

    async def send(obj):
        sent.append(obj)

    server = ConsoleServer(core, {"network": d}, lambda req: {"accepted": True, "message": "ok"})

    async def talk():
        acked = asyncio.Event()
        await server._on_client("not json", send, acked)
        await server._on_client('{"type": "dance"}', send, acked)
        await server._on_client('{"type": "goal", "id": 1, "action": "jump"}', send, acked)
        await server._on_client('{"type": "goal", "id": 2, "action": "cancel"}', send, acked)
        await asyncio.sleep(0.05)
        await server._on_client('{"type": "ack"}', send, acked)
        return acked.is_set()

    assert asyncio.run(talk())
    assert server.bad_input == 3
    replies = {r["id"]: r for r in sent}
    assert not replies[1]["accepted"] and "bad goal request" in replies[1]["message"]
    # without a live organization the console refuses, with the reason the page shows
    assert replies[2] == {
        "type": "goal_reply",
        "id": 2,
        "accepted": False,
        "request": {"action": "cancel", "goal": None, "params": None},
        "message": "no organization service is alive: goals cannot be set",
    }


def test_selection_fields_reach_the_page_as_sent():
    from nad.bus_schemas import NeuralField, NeuralFields

    core, cursor = ConsoleCore({"n": 0}), Cursor()
    core.frame(cursor)
    msg = NeuralFields(
        header=hdr(),
        image_stamp=7,
        first_angle=0.51,
        step=-0.0175,
        fields=[
            NeuralField(
                color="red", activation=[-1.0, 0.5, -1.0], input=[0.0, 2.0, 0.0], peak=1, held=True
            )
        ],
    )
    core.on_fields(msg)
    out = core.frame(cursor)
    assert out is not None and set(out) == {"fields"}
    f = out["fields"]
    assert f["stamp"] == 7 and f["first_angle"] == 0.51 and f["threshold"] == 0.0
    assert f["fields"] == [
        {
            "color": "red",
            "activation": [-1.0, 0.5, -1.0],
            "input": [0.0, 2.0, 0.0],
            "peak": 1,
            "held": True,
        }
    ]
    assert core.frame(cursor) is None  # nothing new
