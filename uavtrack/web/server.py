"""The live map's web server (aiohttp): one page, ``GET /api/state``, and a WebSocket.

- ``GET /``: the page (uavtrack/web/page.html: no build step, nothing fetched from elsewhere).
- ``GET /api/state``: the picture as JSON (uavtrack/web/picture.py; fields in docs/web.md). A
  replay takes ``?frame=K``.
- ``GET /ws``: the same document pushed ``PUSH_HZ`` times a second while the page is open
  (live only). What a client sends on it is ignored.

It never accepts a command: there is no other route and no other method (but HEAD, which
aiohttp answers for every GET). Bound to a loopback address it is open to the machine's own
users; bound elsewhere it needs a token (read from a file), given as ``?token=`` or
``Authorization: Bearer``, on every request. A browser's request from a page of another site
(an Origin header naming another host) is refused on every route.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import logging
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from uavtrack.usage import UsageError

log = logging.getLogger("web")

#: How often the page is sent the picture while it is open (Hz).
PUSH_HZ = 4.0

#: The picture now, or a replay's frame ``frame`` (None: the first); raises LookupError for a
#: frame that does not exist.
StateSource = Callable[[int | None], dict[str, Any]]


class WebConfigError(UsageError):
    """A --web address or token file that cannot be used; the message is one line."""


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (on ``default_host``).

    >>> parse_address("8080"), parse_address("0.0.0.0:9000")
    (('127.0.0.1', 8080), ('0.0.0.0', 9000))
    """
    host, _, port = text.rpartition(":")
    host = host.strip("[]") or default_host
    try:
        number = int(port)
    except ValueError:
        raise WebConfigError(f"--web {text!r}: expected HOST:PORT or PORT") from None
    if not 0 <= number <= 65535:
        raise WebConfigError(f"--web {text!r}: port must be in 0-65535")
    return host, number


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def read_token(host: str, token_file: Path | None) -> str | None:
    """The token a server bound to ``host`` requires: none on loopback without a file; bound
    elsewhere, the file's first line, which must be there and not be empty."""
    if token_file is None:
        if is_loopback(host):
            return None
        raise WebConfigError(
            f"--web {host}: not a loopback address, so the page needs a token:"
            " give --web-token-file FILE (one line, e.g. from `openssl rand -hex 16`)"
        )
    try:
        lines = token_file.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise WebConfigError(f"--web-token-file {token_file}: {exc.strerror}") from None
    token = lines[0].strip() if lines else ""
    if len(token) < 8:
        raise WebConfigError(f"--web-token-file {token_file}: the token must be at least 8"
                             " characters on the first line")  # fmt: skip
    return token


def _authorised(request: web.Request, token: str | None) -> bool:
    if token is None:
        return True
    given = request.query.get("token", "")
    header = request.headers.get("Authorization", "")
    if header.startswith("Bearer "):
        given = header[len("Bearer ") :]
    return hmac.compare_digest(given.encode(), token.encode())


def _same_origin(request: web.Request) -> bool:
    """A browser's request from a page of another site (its Origin names another host) is
    refused: a page the operator visits elsewhere must not read the map (browsers let any page
    open a WebSocket). Requests without an Origin (curl, scripts) pass."""
    origin = request.headers.get("Origin")
    if origin is None:
        return True
    return origin.split("://", 1)[-1].rstrip("/") == request.host


def _document(source: StateSource, frame: int | None) -> str:
    """The picture as strict JSON; a picture that cannot be written (a bug) raises
    :class:`PictureError`, which the caller logs."""
    doc = source(frame)
    try:
        return json.dumps(doc, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise PictureError(str(exc)) from exc


class PictureError(RuntimeError):
    """The picture could not be written as JSON."""


def make_app(source: StateSource, token: str | None = None, live: bool = True) -> web.Application:
    page = resources.files("uavtrack.web").joinpath("page.html").read_text(encoding="utf-8")

    @web.middleware
    async def guard(request: web.Request, handler: Any) -> web.StreamResponse:
        if not _authorised(request, token):
            return web.json_response({"error": "a token is needed (?token=...)"}, status=401)
        if not _same_origin(request):
            return web.json_response({"error": "a page of another site"}, status=403)
        response = await handler(request)
        response.headers["Cache-Control"] = "no-store"
        return response

    async def index(request: web.Request) -> web.Response:
        del request
        return web.Response(text=page, content_type="text/html")

    async def state(request: web.Request) -> web.Response:
        frame = request.query.get("frame")
        if live and frame is not None:
            return web.json_response({"error": "a live map has no frames"}, status=404)
        try:
            number = None if frame is None else int(frame)
        except ValueError:
            return web.json_response({"error": f"no frame {frame!r}"}, status=404)
        try:
            text = _document(source, number)
        except LookupError:
            return web.json_response({"error": f"no frame {frame!r}"}, status=404)
        except PictureError as exc:
            log.error("the picture could not be written as JSON: %s", exc)
            return web.json_response({"error": "the picture could not be written"}, status=500)
        return web.Response(text=text, content_type="application/json")

    async def socket(request: web.Request) -> web.StreamResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)

        async def drain() -> None:  # a client's messages are read and dropped: no commands
            async for msg in ws:
                if msg.type == WSMsgType.ERROR:
                    break

        reader = asyncio.create_task(drain())
        try:
            failed = False
            while not ws.closed:
                try:
                    await ws.send_str(_document(source, None))
                except PictureError as exc:  # this push is skipped; the next may do
                    if not failed:
                        log.error("the picture could not be written as JSON: %s", exc)
                    failed = True
                await asyncio.sleep(1.0 / PUSH_HZ)
        except (ConnectionResetError, RuntimeError):
            pass  # the page went away
        finally:
            reader.cancel()
        return ws

    app = web.Application(middlewares=[guard])
    app.router.add_get("/", index)
    app.router.add_get("/api/state", state)
    if live:
        app.router.add_get("/ws", socket)
    return app


async def serve(app: web.Application, host: str, port: int) -> tuple[web.AppRunner, int]:
    """Start ``app`` on ``host:port`` (0: a free port); the runner (``await runner.cleanup()``
    stops it) and the port it is on."""
    runner = web.AppRunner(app, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, host, port)
    try:
        await site.start()
    except OSError as exc:
        await runner.cleanup()
        raise WebConfigError(f"--web {host}:{port}: cannot listen there ({exc.strerror})") from None
    sockets = site._server.sockets if site._server is not None else []  # type: ignore[union-attr]
    bound = int(sockets[0].getsockname()[1]) if sockets else port
    shown = f"[{host}]" if ":" in host else host
    log.info("live map on http://%s:%d/ (GET /api/state for the JSON)", shown, bound)
    return runner, bound
