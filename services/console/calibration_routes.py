"""The HTTP side of the camera panel's calibration (calibration.py): JSON in, JSON or PNG out.

    GET  /calibration                          the session: folder, colours, frames, marks, last fit
    GET  /calibration/frames/N.png             a grabbed frame as kept in the folder
    GET  /calibration/masks/FIT/COLOR/N.png    a colour's mask on frame N in fit number FIT
    POST /calibration/grab                     keep the newest camera frame
    POST /calibration/show                     {color}: keep the newest frame as showing the colour
                                               (or "floor"), marking what is found in it
    POST /calibration/marks                    {frame, color, rect: [x, y, w, h] | point: [x, y]}
    POST /calibration/marks/delete             {index}
    POST /calibration/frames/delete            {frame}: the frame (its file) and its marks
    POST /calibration/fit                      vision's fitter on every frame and mark
    POST /calibration/save                     {name}: the fitted TOML into the folder

They sit behind the server's AccessGuard like every route (Host, Origin, token). A POST must
also say ``Content-Type: application/json`` (a form of another site cannot, without the
browser asking first) and carry at most MAX_BODY bytes. Errors answer ``{"error": text}``.
Work runs in a worker thread: the WebSocket stream never waits for a fit.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from typing import Any

import numpy as np
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from nad.services.console.calibration import Calibration, CalibrationInputError

MAX_BODY = 4096  # bytes of one request's JSON


async def _body(request: Request) -> Any:
    """The request's JSON (None when empty), read no further than MAX_BODY bytes."""
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise CalibrationInputError(
            f"Content-Type {kind or 'none'!r}; allowed: application/json", 415
        )
    declared = request.headers.get("content-length")
    if declared is not None and (not declared.isdigit() or int(declared) > MAX_BODY):
        raise CalibrationInputError(f"a request body of at most {MAX_BODY} bytes", 413)
    data = b""
    async for chunk in request.stream():
        data += chunk
        if len(data) > MAX_BODY:
            raise CalibrationInputError(f"a request body of at most {MAX_BODY} bytes", 413)
    if not data.strip():
        return None
    try:
        return json.loads(data)
    except (ValueError, UnicodeDecodeError) as err:
        raise CalibrationInputError(f"the body is not JSON: {err}") from None


def _taking(
    session: Calibration,
    newest_frame: Callable[[], np.ndarray | None],
    announce: Callable[[str], None],
    work: Callable[[np.ndarray | None, Any], dict[str, Any]],
) -> Callable[[Any], dict[str, Any]]:
    """A session call on the newest camera frame; a temporary folder it makes is said."""

    def call(data: Any) -> dict[str, Any]:
        fresh = session.folder is None
        state = work(newest_frame(), data)
        if fresh:
            announce(f"calibration frames and marks go to {state['folder']}")
        return state

    return call


def calibration_routes(
    session: Calibration,
    newest_frame: Callable[[], np.ndarray | None],
    announce: Callable[[str], None],
    on_bad: Callable[[str], None],
) -> list[Route]:
    """The routes over ``session``. ``newest_frame``: the camera frame the console holds (BGR,
    None before the first); ``announce``: tells the user (the console's output) where a temporary
    folder was made and where a fit was saved; ``on_bad``: counts and logs a refused request."""

    def json_call(work: Callable[[Any], dict[str, Any]]):
        return _json_endpoint(work, on_bad)

    def png_call(work: Callable[[Request], bytes]):
        return _png_endpoint(work, on_bad)

    def save(data: Any) -> dict[str, Any]:
        state = session.save(data)
        announce(f"calibration saved to {state['saved']}; run vision with it: {state['command']}")
        return state

    async def get_state(_request: Request) -> Response:
        return JSONResponse(await asyncio.to_thread(session.state))

    return [
        Route("/calibration", get_state),
        Route(
            "/calibration/frames/{index:int}.png",
            png_call(lambda r: session.frame_png(r.path_params["index"])),
        ),
        Route(
            "/calibration/masks/{fit:int}/{color:str}/{index:int}.png",
            png_call(
                lambda r: session.mask_png(
                    r.path_params["fit"], r.path_params["color"], r.path_params["index"]
                )
            ),
        ),
        Route(
            "/calibration/grab",
            json_call(
                _taking(session, newest_frame, announce, lambda image, _d: session.grab(image))
            ),
            methods=["POST"],
        ),
        Route(
            "/calibration/show",
            json_call(_taking(session, newest_frame, announce, session.show)),
            methods=["POST"],
        ),
        Route("/calibration/marks", json_call(session.add_mark), methods=["POST"]),
        Route("/calibration/marks/delete", json_call(session.remove_mark), methods=["POST"]),
        Route("/calibration/frames/delete", json_call(session.remove_frame), methods=["POST"]),
        Route("/calibration/fit", json_call(lambda _d: session.run_fit()), methods=["POST"]),
        Route("/calibration/save", json_call(save), methods=["POST"]),
    ]


def _refused(
    err: CalibrationInputError, request: Request, on_bad: Callable[[str], None]
) -> JSONResponse:
    on_bad(f"calibration {request.method} {request.url.path[:60]}: {err}")
    return JSONResponse({"error": str(err)}, status_code=err.status)


def _json_endpoint(work: Callable[[Any], dict[str, Any]], on_bad: Callable[[str], None]):
    """An endpoint that hands the request's JSON body to ``work`` (in a thread) and answers its
    dict as JSON; a refused input as {"error": ...} with its status."""

    async def endpoint(request: Request) -> Response:
        try:
            data = await _body(request)
            return JSONResponse(await asyncio.to_thread(work, data))
        except CalibrationInputError as err:
            return _refused(err, request, on_bad)

    return endpoint


def _png_endpoint(work: Callable[[Request], bytes], on_bad: Callable[[str], None]):
    """An endpoint that answers the PNG ``work`` draws for the request (in a thread), never cached."""

    async def endpoint(request: Request) -> Response:
        try:
            png = await asyncio.to_thread(work, request)
        except CalibrationInputError as err:
            return _refused(err, request, on_bad)
        return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})

    return endpoint
