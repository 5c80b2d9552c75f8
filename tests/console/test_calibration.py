"""The camera panel's calibration endpoints (services/console/calibration*.py) through
starlette's TestClient: grab, mark, fit, refusal, save; the files are the terminal tool's; bad
input, foreign pages and the limits get clear answers."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest
from starlette.testclient import TestClient

from nad.services.console import calibration as calibration_module
from nad.services.console.calibration import Calibration
from nad.services.runtime.web_access import WebAccess
from nad.services.vision.config import VisionConfig, load_vision_config
from nad.services.vision.marks import MarksError, load_marks
from tests.console.calibration_scene import URL, console_server, make_scene, refit_in_terminal
from tests.helpers.procs import REPO


@pytest.fixture(scope="module")
def scene():
    return make_scene()


def _grab_all(core, client, scene) -> None:
    for i in range(len(scene.images)):
        core.on_image(scene.message(i))
        r = client.post("/calibration/grab", json={})
        assert r.status_code == 200, r.text
        assert r.json()["grabbed"] == i


def _mark_all(client, scene, extra=()) -> int:
    n = 0
    for i, ms in scene.marks.items():
        for m in [*ms, *(e for e in extra if e.frame == i)]:
            r = client.post(
                "/calibration/marks", json={"frame": i, "color": m.color, "rect": list(m.rect)}
            )
            assert r.status_code == 200, r.text
            n += 1
    return n


def test_grab_mark_fit_save_and_the_terminal_tool_refits_from_the_same_files(
    scene, console, tmp_path
):
    core, server, client, announced = console
    folder = tmp_path / "calibration"
    r = client.post("/calibration/grab", json={})
    assert r.status_code == 409 and "no camera frame yet" in r.json()["error"]
    _grab_all(core, client, scene)
    r = client.post("/calibration/grab", json={})  # the camera's newest frame did not change
    assert r.status_code == 409 and "already grabbed (frame 5)" in r.json()["error"]
    n = _mark_all(client, scene)
    click = client.post("/calibration/marks", json={"frame": 1, "color": "floor", "point": [0, 60]})
    assert click.status_code == 200
    assert click.json()["marks"][-1]["rect"] == [0, 56, 5, 9]  # 9x9 around the click, clipped
    client.post("/calibration/marks/delete", json={"index": n})  # the click goes again
    state = client.get("/calibration").json()
    assert len(state["frames"]) == len(scene.images) and len(state["marks"]) == n
    assert state["folder"] == str(folder.resolve())

    fitted = client.post("/calibration/fit", json={}).json()["fit"]
    assert fitted["ok"] and fitted["current"], fitted
    assert {c["name"] for c in fitted["colors"]} == set(VisionConfig.default().names)
    assert any("floor pixels taken" in line for line in fitted["lines"])
    # the red mask on the frame where red is marked covers the mark, painted in red
    i, red = next((i, m) for i, ms in scene.marks.items() for m in ms if m.color == "red")
    png = client.get(f"/calibration/masks/{fitted['number']}/red/{i}.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    picture = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_COLOR)
    assert picture.shape == scene.images[i].shape
    x, y, w, h = red.rect
    inside = picture[y + 1 : y + h - 1, x + 1 : x + w - 1].reshape(-1, 3)
    assert (inside[:, 2] > 150).mean() > 0.9 and (inside[:, 0] < 100).mean() > 0.9  # red ink

    saved = client.post("/calibration/save", json={"name": "my-camera.toml"}).json()
    path = folder.resolve() / "my-camera.toml"
    assert saved["saved"] == str(path) and saved["command"] == f"nad-vision --config {path}"
    assert any(saved["command"] in line for line in announced)
    assert load_vision_config(path).constancy.enabled  # a valid configuration

    _check_the_terminal_refits(folder, path, state, n, tmp_path / "terminal.toml")
    again = Calibration(VisionConfig.default(), folder).state()  # a new console resumes the folder
    assert again["frames"] == state["frames"] and again["marks"] == state["marks"]

    _check_a_frame_removed(client, scene, core, folder, n)


def _check_the_terminal_refits(folder, path, state, n: int, out) -> None:
    # the folder holds what `nad vision calibrate` reads: it refits the very same TOML
    assert len(load_marks(folder / "marks.toml")) == n
    assert refit_in_terminal(folder, out) == 0
    assert out.read_text() == path.read_text()
    assert state["terminal"].startswith(
        f"nad vision calibrate {folder.resolve() / 'frames'} --marks "
    )


def _check_a_frame_removed(client, scene, core, folder, n: int) -> None:
    # a frame removed goes from the folder with its marks; the fit shown is no longer current
    first = scene.marks[min(scene.marks)]
    after = client.post("/calibration/frames/delete", json={"frame": min(scene.marks)}).json()
    assert len(after["frames"]) == len(scene.images) - 1 and len(after["marks"]) == n - len(first)
    assert len(list((folder / "frames").iterdir())) == len(scene.images) - 1
    assert len(load_marks(folder / "marks.toml")) == n - len(first) and not after["fit"]["current"]
    core.on_image(scene.message(min(scene.marks)))  # no longer grabbed: may be grabbed again
    assert client.post("/calibration/grab", json={}).status_code == 200


def test_two_colours_that_cannot_be_separated_are_refused_by_name(scene, console):
    core, server, client, _ = console
    _grab_all(core, client, scene)
    from nad.services.vision.marks import Mark

    twins = [
        Mark(i, "lightgreen", m.rect)
        for i, ms in scene.marks.items()
        for m in ms
        if m.color == "green"
    ]
    _mark_all(client, scene, twins)
    fitted = client.post("/calibration/fit", json={}).json()["fit"]
    assert not fitted["ok"]
    assert set(fitted["colors"]) == {"green", "lightgreen"}
    assert "cannot separate" in fitted["refused"] and "lightgreen" in fitted["refused"]
    r = client.post("/calibration/save", json={"name": "x.toml"})
    assert r.status_code == 409 and "no successful fit" in r.json()["error"]


def test_bad_requests_get_a_clear_error_and_the_console_goes_on(scene, console):
    core, server, client, _ = console
    core.on_image(scene.message(0))
    assert client.post("/calibration/grab", json={}).status_code == 200

    def error(path: str, status: int, **kw) -> str:
        r = client.post(path, **kw)
        assert r.status_code == status, (path, kw, r.status_code, r.text)
        return r.json()["error"]

    mark = "/calibration/marks"
    assert "not inside the 160x120 frame" in error(
        mark, 400, json={"frame": 0, "color": "red", "rect": [150, 0, 20, 5]}
    )
    assert "not inside" in error(
        mark, 400, json={"frame": 0, "color": "red", "rect": [-1, 0, 2, 2]}
    )
    assert "outside the 160x120 frame" in error(
        mark, 400, json={"frame": 0, "color": "red", "point": [160, 3]}
    )
    assert "'color' is 'pink'; allowed: blue, floor" in error(
        mark, 400, json={"frame": 0, "color": "pink", "rect": [0, 0, 2, 2]}
    )
    assert "'frame' is 3; allowed: 0..0" in error(
        mark, 404, json={"frame": 3, "color": "red", "rect": [0, 0, 2, 2]}
    )
    assert "'frame' is True" in error(
        mark, 400, json={"frame": True, "color": "red", "rect": [0, 0, 2, 2]}
    )
    assert "exactly one of 'rect'" in error(mark, 400, json={"frame": 0, "color": "red"})
    assert "'rect' holds '1'" in error(
        mark, 400, json={"frame": 0, "color": "red", "rect": ["1", 0, 2, 2]}
    )
    assert "unknown field 'colour'" in error(mark, 400, json={"frame": 0, "colour": "red"})
    assert "a JSON object" in error(mark, 400, json=[1, 2])
    assert "not JSON" in error(
        mark, 400, content=b"{frame", headers={"content-type": "application/json"}
    )
    assert "application/json" in error(
        mark, 415, content=b"frame=0", headers={"content-type": "text/plain"}
    )
    assert "at most 4096 bytes" in error(mark, 413, json={"frame": 0, "color": "x" * 5000})
    assert "'index' is 7" in error("/calibration/marks/delete", 400, json={"index": 7})
    assert "'frame' is None" in error("/calibration/frames/delete", 400, json={})
    for name in ("../x.toml", "marks.toml", "sub/x.toml", "x.txt", 3):
        assert "'name'" in error("/calibration/save", 400, json={"name": name})
    assert "nothing is marked" in error("/calibration/fit", 409, json={})
    assert client.get("/calibration/masks/1/red/0.png").status_code == 404
    assert client.get("/calibration/frames/9.png").status_code == 404
    assert server.bad_input >= 18  # each counted (and logged)
    assert client.get("/calibration").json()["marks"] == []  # nothing bad was kept
    assert client.get("/calibration/frames/0.png").content[:4] == b"\x89PNG"


def test_without_a_folder_a_temporary_one_is_made_at_the_first_grab_and_named(
    scene, monkeypatch, tmp_path
):
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # tempfile's folder: this test's
    monkeypatch.setattr("tempfile.tempdir", None)
    announced: list[str] = []
    core, server = console_server(None, announced)
    with TestClient(server.asgi, base_url=URL) as client:
        assert client.get("/calibration").json()["folder"] is None
        core.on_image(scene.message(0))
        folder = client.post("/calibration/grab", json={}).json()["folder"]
    assert folder.startswith(str(tmp_path.resolve() / "nad-calibration-"))
    assert (tmp_path / folder / "frames" / "frame_0000.png").exists()
    assert announced == [f"calibration frames and marks go to {folder}"]


def test_another_sites_page_and_a_missing_token_are_refused(scene, tmp_path):
    core, server = console_server(tmp_path / "c")
    core.on_image(scene.message(0))
    with TestClient(server.asgi, base_url=URL) as client:
        r = client.post("/calibration/grab", json={}, headers={"origin": "http://evil.example"})
        assert r.status_code == 403 and "another site's" in r.text
        r = client.post("/calibration/grab", json={}, headers={"host": "evil.example:8080"})
        assert r.status_code == 403
        assert client.get("/calibration").json()["frames"] == []  # neither reached the session
        r = client.post(
            "/calibration/grab", json={}, headers={"origin": URL}
        )  # the console's own page
        assert r.status_code == 200 and len(r.json()["frames"]) == 1
    token = "t" * 20
    core, server = console_server(tmp_path / "d")
    server.asgi.access = WebAccess(token=token)
    core.on_image(scene.message(0))
    with TestClient(server.asgi, base_url=URL) as client:
        assert client.post("/calibration/grab", json={}).status_code == 401
        assert client.get("/calibration/frames/0.png").status_code == 401
        assert client.post(f"/calibration/grab?token={token}", json={}).status_code == 200


def test_frames_marks_and_frame_size_are_bounded(scene, console, monkeypatch):
    core, server, client, _ = console
    monkeypatch.setattr(calibration_module, "MAX_FRAMES", 2)
    monkeypatch.setattr(calibration_module, "MAX_MARKS", 3)
    for i in range(2):
        core.on_image(scene.message(i))
        assert client.post("/calibration/grab", json={}).status_code == 200
    core.on_image(scene.message(2))
    r = client.post("/calibration/grab", json={})
    assert r.status_code == 409 and "2 frames grabbed, the most" in r.json()["error"]
    for _ in range(3):
        assert (
            client.post(
                "/calibration/marks", json={"frame": 0, "color": "floor", "point": [5, 5]}
            ).status_code
            == 200
        )
    r = client.post("/calibration/marks", json={"frame": 0, "color": "floor", "point": [5, 5]})
    assert r.status_code == 409 and "3 marks" in r.json()["error"]
    monkeypatch.setattr(calibration_module, "MAX_FRAMES", 40)
    monkeypatch.setattr(calibration_module, "MAX_FRAME_PIXELS", 100)
    r = client.post("/calibration/grab", json={})
    assert (
        r.status_code == 409 and "160x120 px, more than the console's 100 px" in r.json()["error"]
    )


def test_a_folder_whose_marks_do_not_fit_it_is_refused_naming_the_file(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "frame_0000.png"), np.full((12, 16, 3), 128, np.uint8))
    marks = tmp_path / "marks.toml"
    for text, says in (
        ('frame = "frames/frame_0000.png"\ncolor = "pink"\nrect = [0, 0, 2, 2]', "'pink'"),
        ('frame = "frames/gone.png"\ncolor = "red"\nrect = [0, 0, 2, 2]', "not among"),
        ('frame = 0\ncolor = "red"\nrect = [10, 0, 9, 2]', "reaches outside"),
    ):
        marks.write_text("[[mark]]\n" + text + "\n")
        with pytest.raises(MarksError) as err:
            Calibration(VisionConfig.default(), tmp_path)
        assert str(marks) in str(err.value) and says in str(err.value)
    marks.write_text('[[mark]]\nframe = 0\ncolor = "red"\nrect = [1, 2, 3, 4]\n')
    assert Calibration(VisionConfig.default(), tmp_path).state()["marks"] == [
        {"index": 0, "frame": 0, "color": "red", "rect": [1, 2, 3, 4]}
    ]  # a frame number works too


def test_a_bad_calibration_folder_or_vision_config_is_a_usage_error(tmp_path):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("x")
    bad = tmp_path / "bad.toml"
    bad.write_text("[colors.red]\nhue = [1]\n")
    for args, named in (
        (("--calibration-dir", str(not_a_folder)), str(not_a_folder)),
        (("--vision-config", str(bad)), "bad.toml"),
    ):
        r = subprocess.run(
            [sys.executable, "-m", "nad.tools.nad", "console", "--port", "0", *args],
            cwd=REPO,
            timeout=60,
            capture_output=True,
            text=True,
        )
        assert r.returncode == 2 and named in r.stderr and "Traceback" not in r.stderr, r.stderr
