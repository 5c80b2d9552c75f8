"""The camera panel's "show in turn" step (POST /calibration/show) through starlette's
TestClient: plain floor first, then each brick and patch; the marks vision's in_turn finds go
into the session's files, the fit and save are the panel's own; bad input, foreign pages and
the bounds get clear answers as on the other calibration routes."""

from __future__ import annotations

import pytest
from starlette.testclient import TestClient

from nad.services.console import calibration as calibration_module
from nad.services.vision.config import load_vision_config
from nad.services.vision.marks import FLOOR, load_marks
from tests.console.calibration_scene import URL, console_server, make_showing, refit_in_terminal


@pytest.fixture(scope="module")
def showing():
    return make_showing()


def _show(core, client, scene, i: int, color: str):
    core.on_image(scene.message(i))
    return client.post("/calibration/show", json={"color": color})


def test_show_floor_then_each_colour_fit_save_and_the_terminal_refits(showing, console, tmp_path):
    core, server, client, announced = console
    scene, names = showing
    r = _show(core, client, scene, 1, names[1])
    assert r.status_code == 409 and "show the plain floor first" in r.json()["error"]
    for i, color in enumerate(names):
        r = _show(core, client, scene, i, color)
        assert r.status_code == 200, r.text
        got = r.json()
        assert got["grabbed"] == i and got["shown"]["color"] == color
        assert got["shown"]["pixels"] > 0 and got["shown"]["marks"] >= 1
        assert {m["color"] for m in got["marks"] if m["frame"] == i} == {color}
    state = client.get("/calibration").json()
    assert state["showing"] == {"floor": True, "shown": names}
    folder = tmp_path / "calibration"
    marks = load_marks(folder / "marks.toml")
    assert {m.color for m in marks} == set(names) and len(marks) == len(state["marks"])
    fitted = client.post("/calibration/fit", json={}).json()["fit"]
    assert fitted["ok"], fitted
    assert {c["name"] for c in fitted["colors"]} == set(names) - {FLOOR}
    saved = client.post("/calibration/save", json={"name": "shown.toml"}).json()["saved"]
    config = load_vision_config(saved)
    assert config.constancy.enabled
    again = tmp_path / "again.toml"
    assert refit_in_terminal(folder, again) == 0
    assert again.read_text() == (folder / "shown.toml").read_text()


def test_show_refuses_bad_requests_and_a_frame_showing_nothing(showing, console):
    core, server, client, _ = console
    scene, names = showing

    def error(status: int, **kw) -> str:
        r = client.post("/calibration/show", **kw)
        assert r.status_code == status, (kw, r.status_code, r.text)
        return r.json()["error"]

    assert "no camera frame yet" in error(409, json={"color": FLOOR})
    core.on_image(scene.message(0))
    assert "'color' is 'pink'" in error(400, json={"color": "pink"})
    assert "a JSON object {color}" in error(400, json={"color": FLOOR, "frame": 0})
    assert "a JSON object {color}" in error(400, json=[FLOOR])
    assert "application/json" in error(
        415, content=b"color=floor", headers={"content-type": "text/plain"}
    )
    assert "at most 4096 bytes" in error(413, json={"color": "x" * 5000})
    assert client.post("/calibration/show", json={"color": FLOOR}).status_code == 200
    # the floor again, shown as red: nothing differs from the floor, the frame is not kept
    core.on_image(scene.message(0))
    text = error(422, json={"color": "red"})
    assert "'red'" in text and "differs from the floor" in text
    state = client.get("/calibration").json()
    assert len(state["frames"]) == 1 and state["showing"]["shown"] == [FLOOR]
    assert server.bad_input >= 7


def test_show_is_bounded_and_guarded_like_the_other_routes(showing, console, monkeypatch, tmp_path):
    core, server, client, _ = console
    scene, names = showing
    monkeypatch.setattr(calibration_module, "MAX_FRAMES", 1)
    assert _show(core, client, scene, 0, FLOOR).status_code == 200
    r = _show(core, client, scene, 1, names[1])
    assert r.status_code == 409 and "1 frames grabbed, the most" in r.json()["error"]
    monkeypatch.setattr(calibration_module, "MAX_FRAMES", 40)
    monkeypatch.setattr(
        calibration_module, "MAX_MARKS", len(client.get("/calibration").json()["marks"])
    )
    r = _show(core, client, scene, 1, names[1])
    assert r.status_code == 409 and "marks, the most" in r.json()["error"]
    monkeypatch.setattr(calibration_module, "MAX_FRAME_PIXELS", 100)
    r = _show(core, client, scene, 2, names[2])
    assert r.status_code == 409 and "more than the console's 100 px" in r.json()["error"]
    core2, server2 = console_server(tmp_path / "other")
    core2.on_image(scene.message(0))
    with TestClient(server2.asgi, base_url=URL) as other:
        r = other.post(
            "/calibration/show", json={"color": FLOOR}, headers={"origin": "http://evil.example"}
        )
        assert r.status_code == 403
        assert other.get("/calibration").json()["frames"] == []
