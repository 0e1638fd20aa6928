"""``groundstation tui --web``: the ground station served to one browser tab, privately.

The TUI runs as a child process (``python -m groundstation.cli [--sim-deck ...] tui --web-session ...``)
that speaks Textual's web-driver protocol on its standard input and output; textual-serve's
``AppService`` starts it and relays its frames, and its page script (``textual.js``, served from the
installed textual-serve) draws them. Around that, this server adds what a ground station that flies needs:

- **Private.** A random token (``secrets.token_urlsafe``) is printed with the URL at start. Every
  request (the page, its assets, downloads, the WebSocket) needs it, as ``?token=`` or, after the first
  page load, as an HttpOnly, SameSite=Strict cookie (then the page redirects to its address without the
  token). The ``Host`` header must name this server (loopback names only, unless ``--allow-remote``),
  and a WebSocket upgrade must carry an ``Origin`` equal to the served host: a cross-origin upgrade is
  refused with 403, as is anything without the token.
- **One live session.** One WebSocket at a time drives one TUI process. A second tab is told in its
  terminal that another tab holds the ground station, and closed. A tab that connects while the previous
  session is still ending (landing) waits for it to end, and then starts afresh: it takes over only once
  the first session is gone.
- **The session going away lands the flight.** When the WebSocket closes (tab closed, reloaded, the
  browser gone silent past the heartbeat) or this server is stopped (Ctrl-C, SIGTERM, SIGHUP), the child
  is sent textual-serve's "quit" packet, which its driver (``groundstation/tui/web_driver.py``) turns
  into the path of the first ctrl+q: a flight lands before the process exits. Meanwhile its output is
  read and dropped, so the landing never blocks on a full pipe. If the child has not exited after
  ``END_WAIT_S`` it is killed, and that is logged. The child runs in its own session, so the terminal's
  signals reach only this server, which forwards the end as "quit".

Nothing here imports Textual: the server side needs aiohttp and textual-serve only.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import ipaddress
import logging
import secrets
import signal
import socket
import time
from collections.abc import Sequence
from pathlib import Path

import textual_serve
from aiohttp import WSMsgType, web
from aiohttp.web_runner import GracefulExit
from textual_serve.app_service import AppService
from textual_serve.download_manager import DownloadManager

logger = logging.getLogger(__name__)

# The app quits after at most QUIT_LAND_S (20 s) of landing plus QUIT_STOP_S (5 s) after the motors were
# stopped (groundstation/tui/app.py); beyond that (and a margin for its shutdown) the child is killed.
END_WAIT_S = 40.0
# A reload closes the old tab's WebSocket about when the new one connects: a newcomer waits this long
# for a live session to go away before it is told that another tab holds the ground station.
HANDOVER_GRACE_S = 2.0
HEARTBEAT_S = 15.0
STATIC_DIR = Path(textual_serve.__file__).resolve().parent / "static"
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")


def is_loopback(host: str) -> bool:
    """True for an address or name that only this machine can reach (``0.0.0.0`` is every address)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _terminal_text(*lines: str) -> bytes:
    """Bytes for the page's terminal: clear it, then the lines (the page draws binary frames as text)."""
    return ("\x1b[2J\x1b[H" + "\r\n".join(lines) + "\r\n").encode()


class WebSession(AppService):
    """The one TUI process of the live tab: textual-serve's ``AppService``, started without a shell and in
    its own session, and ended by landing first (``end``). Once its tab has gone (``detach``) the process's
    output is read and dropped until it exits."""

    def __init__(self, argv: Sequence[str], websocket: web.WebSocketResponse, downloads: DownloadManager):
        super().__init__(
            " ".join(argv),  # shown in textual-serve's log lines only; the process gets argv itself
            write_bytes=websocket.send_bytes,
            write_str=websocket.send_str,
            close=websocket.close,
            download_manager=downloads,
        )
        self.argv = list(argv)
        self.websocket = websocket
        self.started_at = time.strftime("%H:%M:%S")
        self.live = True  # its tab's WebSocket is open
        self.gone = asyncio.Event()  # set when the tab went away
        self.ended = asyncio.Event()  # set when the process has exited
        self.returncode: int | None = None
        self._end_task: asyncio.Future | None = None

    async def _open_app_process(self, width: int = 80, height: int = 24):
        self._process = process = await asyncio.create_subprocess_exec(
            *self.argv,
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE,
            env=self._build_environment(width=width, height=height),
            start_new_session=True,
        )
        self._stdin = process.stdin
        return process

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    def detach(self) -> None:
        """The tab has gone: from now on the process's frames go nowhere."""
        self.live = False
        self.gone.set()

    async def on_data(self, payload: bytes) -> None:
        if not self.live:
            return
        try:
            await super().on_data(payload)
        except (ConnectionResetError, RuntimeError):
            self.detach()

    async def on_meta(self, data: bytes) -> None:
        if self.live:
            try:
                await super().on_meta(data)
            except (ConnectionResetError, RuntimeError):
                self.detach()

    async def end(self, timeout_s: float = END_WAIT_S) -> int | None:
        """Ask the process to quit (it lands a flight first), read its output until it exits, and return
        its exit code; kill it if it has not exited after ``timeout_s``. Every caller (the tab's handler,
        the server's shutdown) waits for the same, single ending."""
        self.detach()
        if self._end_task is None:
            self._end_task = asyncio.ensure_future(self._end_once(timeout_s))
        return await asyncio.shield(self._end_task)

    async def _end_once(self, timeout_s: float) -> int | None:
        process = self._process
        try:
            if process is not None:
                try:
                    await asyncio.wait_for(self._finish(process), timeout_s)
                except TimeoutError:
                    logger.error(
                        "web TUI: the ground station (pid %s) had not exited %.0f s after its tab went "
                        "away: killed",
                        process.pid,
                        timeout_s,
                    )
                    if process.returncode is None:
                        process.kill()
                    await process.wait()
                self.returncode = process.returncode
        finally:
            self.ended.set()
        return self.returncode

    async def _finish(self, process) -> None:
        await self.stop()  # textual-serve: cancel downloads, send "quit", read the output to its end
        await process.wait()


class WebTui:
    """The aiohttp application that serves ``command`` (the TUI's argv) to one tab at a time."""

    def __init__(
        self,
        command: Sequence[str],
        host: str = "127.0.0.1",
        port: int = 8000,
        *,
        allow_remote: bool = False,
        token: str | None = None,
        title: str = "neuro-crazyflie ground station",
    ) -> None:
        self.command = list(command)
        self.host = host
        self.port = port
        self.allow_remote = allow_remote
        self.token = token or secrets.token_urlsafe(32)
        self.title = title
        self.cookie_name = f"neurocf-tui-{port}"  # cookies ignore the port: one name per server
        self.downloads = DownloadManager()
        self.session: WebSession | None = None
        self._ending: set[asyncio.Task] = set()

    # ------------------------------------------------------------------ addresses
    @property
    def url(self) -> str:
        """The address to open, with its token (for a wildcard --host, with this machine's name)."""
        shown = self.host
        with contextlib.suppress(ValueError):
            if ipaddress.ip_address(shown.strip("[]")).is_unspecified:
                shown = socket.gethostname()
        if ":" in shown and not shown.startswith("["):
            shown = f"[{shown}]"
        return f"http://{shown}:{self.port}/?token={self.token}"

    def _host_allowed(self, request: web.Request) -> bool:
        """The Host header names this server. With --allow-remote any name may (the token decides)."""
        if self.allow_remote:
            return True
        names = {*LOOPBACK_NAMES, self.host.lower()}
        return request.host.lower() in {f"{name}:{self.port}" for name in names}

    def _origin_allowed(self, request: web.Request) -> bool:
        origin = request.headers.get("Origin", "")
        return origin.lower() == f"http://{request.host}".lower()

    def _has_token(self, request: web.Request) -> bool:
        offered = request.query.get("token") or request.cookies.get(self.cookie_name) or ""
        return secrets.compare_digest(offered.encode(), self.token.encode())

    # ------------------------------------------------------------------ the application
    def make_app(self) -> web.Application:
        app = web.Application(middlewares=[self._guard])
        app.add_routes(
            [
                web.get("/", self.handle_index),
                web.get("/ws", self.handle_websocket),
                web.get("/download/{key}", self.handle_download),
                web.static("/static", STATIC_DIR),
            ]
        )
        app.on_shutdown.append(self._on_shutdown)
        return app

    @web.middleware
    async def _guard(self, request: web.Request, handler):
        if not self._host_allowed(request):
            return _refusal(
                f"this ground station answers on {self.host}:{self.port} only, not {request.host}"
            )
        if request.path == "/ws" and not self._origin_allowed(request):
            origin = request.headers.get("Origin", "no Origin")
            return _refusal(f"a WebSocket from {origin} is not from this page (http://{request.host})")
        if not self._has_token(request):
            return _refusal(
                "this ground station is private: open the address with ?token= that "
                "'groundstation tui --web' printed when it started"
            )
        response = await handler(request)
        fresh = "token" in request.query and request.cookies.get(self.cookie_name) != self.token
        if fresh and not response.prepared:  # a WebSocket's headers are long sent
            response.set_cookie(self.cookie_name, self.token, httponly=True, samesite="Strict", path="/")
        return response

    async def handle_index(self, request: web.Request) -> web.StreamResponse:
        if "token" in request.query:  # keep the token out of the address bar and the history
            rest = {k: v for k, v in request.query.items() if k != "token"}
            target = request.rel_url.with_query(rest).path_qs if rest else "/"
            return web.Response(status=303, headers={"Location": target, "Cache-Control": "no-store"})
        font_size = request.query.get("fontsize", "16")
        if not font_size.isdigit():
            font_size = "16"
        page = _PAGE.format(
            title=html.escape(self.title),
            ws_url=html.escape(f"ws://{request.host}/ws"),
            font_size=font_size,
        )
        return web.Response(
            text=page,
            content_type="text/html",
            headers={
                "Cache-Control": "no-store",
                "X-Frame-Options": "DENY",
                "Referrer-Policy": "no-referrer",
            },
        )

    async def handle_download(self, request: web.Request) -> web.StreamResponse:
        key = request.match_info["key"]
        try:
            meta = await self.downloads.get_download_metadata(key)
        except KeyError:
            raise web.HTTPNotFound(text=f"no download {key!r}") from None
        response = web.StreamResponse()
        response.content_type = meta.mime_type or "application/octet-stream"
        if meta.encoding:
            response.charset = meta.encoding
        how = "inline" if meta.open_method == "browser" else "attachment"
        response.headers["Content-Disposition"] = f'{how}; filename="{meta.file_name}"'
        await response.prepare(request)
        async for chunk in self.downloads.download(key):
            await response.write(chunk)
        await response.write_eof()
        return response

    # ------------------------------------------------------------------ the one session
    async def handle_websocket(self, request: web.Request) -> web.WebSocketResponse:
        websocket = web.WebSocketResponse(heartbeat=HEARTBEAT_S)
        await websocket.prepare(request)
        session = await self._claim(websocket)
        if session is None:
            held = self.session
            await websocket.send_bytes(
                _terminal_text(
                    "This ground station is open in another browser tab"
                    + (f" (since {held.started_at})." if held else "."),
                    "One tab at a time holds it. Close the other tab (a flight it flies lands), "
                    "then reload this one.",
                )
            )
            await websocket.close()
            return websocket
        try:
            await session.start(_int(request.query.get("width"), 80), _int(request.query.get("height"), 24))
            await self._relay(websocket, session)
        finally:
            session.detach()
            ending = asyncio.ensure_future(self._end(session))
            self._ending.add(ending)
            ending.add_done_callback(self._ending.discard)
            await asyncio.shield(ending)
        return websocket

    async def _claim(self, websocket: web.WebSocketResponse) -> WebSession | None:
        """The session slot for this WebSocket, or None when another tab holds it. A session that is still
        ending is waited for (the tab is told so); a live one gets ``HANDOVER_GRACE_S`` to go away."""
        deadline = asyncio.get_running_loop().time() + HANDOVER_GRACE_S
        told = False
        while True:
            current = self.session
            if current is None or current.ended.is_set():
                self.session = WebSession(self.command, websocket, self.downloads)
                return self.session
            if current.live:
                left = deadline - asyncio.get_running_loop().time()
                if left <= 0:
                    return None
                try:
                    await asyncio.wait_for(current.gone.wait(), left)
                except TimeoutError:
                    return None
                continue
            if not told:
                told = True
                await websocket.send_bytes(
                    _terminal_text(
                        "The previous session is ending (a flight it flew is landing).",
                        "This tab starts a new one as soon as it has.",
                    )
                )
            await current.ended.wait()

    async def _relay(self, websocket: web.WebSocketResponse, session: WebSession) -> None:
        """The browser's messages to the process, as textual-serve's protocol has them."""
        async for message in websocket:
            if message.type != WSMsgType.TEXT:
                continue
            try:
                kind, *rest = message.json()
            except (ValueError, TypeError):
                continue
            if kind == "stdin" and rest and isinstance(rest[0], str):
                await session.send_bytes(rest[0].encode("utf-8"))
            elif kind == "resize" and rest and isinstance(rest[0], dict):
                size = rest[0]
                await session.set_terminal_size(_int(size.get("width"), 80), _int(size.get("height"), 24))
            elif kind == "ping" and rest:
                await websocket.send_json(["pong", rest[0]])
            elif kind == "blur":
                await session.blur()
            elif kind == "focus":
                await session.focus()

    async def _end(self, session: WebSession) -> None:
        code = await session.end()
        print(f"session of {session.started_at} ended: the ground station exited (code {code})", flush=True)
        if self.session is session:
            self.session = None

    async def _on_shutdown(self, app: web.Application) -> None:
        """The server is stopping: end the session (landing its flight) before anything closes."""
        session = self.session
        if session is not None and not session.ended.is_set():
            print("stopping: the ground station quits first (a flight lands)...", flush=True)
            session.detach()
            try:
                await asyncio.wait_for(session.websocket.close(), 2.0)
            except TimeoutError:
                pass
            await session.end()
        if self._ending:
            await asyncio.gather(*self._ending, return_exceptions=True)

    # ------------------------------------------------------------------ running
    def serve(self) -> None:
        """Serve until Ctrl-C, SIGTERM or SIGHUP; then end the session (landing first) and return."""
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)

        def request_exit() -> None:
            raise GracefulExit()

        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            loop.add_signal_handler(sig, request_exit)
        try:
            web.run_app(
                self.make_app(),
                host=self.host,
                port=self.port,
                handle_signals=False,
                loop=loop,
                print=None,
                shutdown_timeout=END_WAIT_S + 5,
                access_log=None,
            )
        finally:
            asyncio.set_event_loop(None)


def _int(value: object, default: int) -> int:
    try:
        return max(1, min(int(value), 1000))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return default


def _refusal(text: str) -> web.Response:
    return web.Response(status=403, text=f"403: {text}\n", headers={"Cache-Control": "no-store"})


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<link rel="stylesheet" href="/static/css/xterm.css">
<script src="/static/js/textual.js"></script>
<style>
html, body {{ margin: 0; height: 100%; background: #0c181f; color: #e8e8e8; font-family: monospace; }}
#terminal {{ position: absolute; inset: 0; }}
#ended {{ display: none; position: fixed; left: 0; right: 0; bottom: 0; z-index: 10;
          padding: 8px 16px; background: #4a1780; }}
body.-closed #ended {{ display: block; }}
#ended a {{ color: #fff; }}
</style>
</head>
<body>
<div id="terminal" class="textual-terminal" data-session-websocket-url="{ws_url}"
     data-font-size="{font_size}"></div>
<div id="ended">Disconnected from the ground station. <a href="/">Reload</a>
(one browser tab at a time holds it; closing the tab that flies lands the flight).</div>
</body>
</html>
"""
