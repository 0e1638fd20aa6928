"""``groundstation tui --web`` is private by default: without its token nothing is served (the page, its
assets, downloads, the WebSocket), a WebSocket upgrade from another origin or to another host name is
refused, and a host other machines can reach needs ``--allow-remote`` (which still requires the token).

These requests are all refused before any TUI process starts, so no test here starts a ground station."""

from __future__ import annotations

import socket

import pytest
from web_helpers import request, web_server, websocket_upgrade

from groundstation.cli import build_parser, main
from groundstation.cli.tui_cmd import _tui_command


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with web_server(tmp_path_factory.mktemp("web")) as running:
        yield running


def test_the_page_needs_the_token(server):
    assert request(server.port, "/").status == 403
    assert request(server.port, "/?token=not-the-token").status == 403
    refused = request(server.port, "/", {"Cookie": "neurocf-tui-1=" + server.token})  # another server's
    assert refused.status == 403
    assert b"private" in refused.body  # says what to do: open the printed address


def test_the_token_once_then_a_cookie(server):
    first = request(server.port, f"/?token={server.token}")
    assert first.status == 303 and first.getheader("Location") == "/"  # the token leaves the address bar
    cookie = first.getheader("Set-Cookie")
    assert cookie.startswith(f"neurocf-tui-{server.port}={server.token};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    page = request(server.port, "/", {"Cookie": f"neurocf-tui-{server.port}={server.token}"})
    assert page.status == 200 and b"textual.js" in page.body
    assert f"ws://127.0.0.1:{server.port}/ws".encode() in page.body


def test_assets_and_downloads_need_the_token(server):
    cookie = {"Cookie": f"neurocf-tui-{server.port}={server.token}"}
    assert request(server.port, "/static/js/textual.js").status == 403
    assert request(server.port, "/static/js/textual.js", cookie).status == 200
    assert request(server.port, "/download/some-key").status == 403
    assert request(server.port, "/download/some-key", cookie).status == 404  # allowed, but no such file


def test_a_websocket_without_the_token_is_refused(server):
    origin = f"http://127.0.0.1:{server.port}"
    assert websocket_upgrade(server.port, "/ws", origin).status == 403
    assert websocket_upgrade(server.port, "/ws?token=wrong", origin).status == 403


def test_a_cross_origin_websocket_is_refused_even_with_the_token(server):
    # what a page at evil.example could send from the operator's browser (it would carry the cookie)
    cookie = {"Cookie": f"neurocf-tui-{server.port}={server.token}"}
    for origin in ("http://evil.example", f"http://evil.example:{server.port}", "null", None):
        response = websocket_upgrade(server.port, "/ws", origin, cookie)
        assert response.status == 403, origin
        assert b"not from this page" in response.body


def test_another_host_name_is_refused(server):
    # DNS rebinding: evil.example resolving to 127.0.0.1 makes its page same-origin with itself only
    host = f"evil.example:{server.port}"
    headers = {"Host": host, "Cookie": f"neurocf-tui-{server.port}={server.token}"}
    assert request(server.port, "/", headers).status == 403
    upgrade = websocket_upgrade(server.port, "/ws", f"http://{host}", headers)
    assert upgrade.status == 403
    assert request(server.port, "/", {"Host": f"localhost:{server.port}"}).status == 403  # still no token
    ok = request(server.port, "/", {"Host": f"localhost:{server.port}", "Cookie": headers["Cookie"]})
    assert ok.status == 200


@pytest.mark.parametrize("host", ["0.0.0.0", "192.0.2.7", "::", "groundstation.example"])
def test_a_remote_host_needs_allow_remote(host, capsys):
    assert main(["tui", "--web", "--host", host, "--port", "8000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--allow-remote" in err[0] and host in err[0]


def test_allow_remote_still_requires_the_token(tmp_path):
    with web_server(tmp_path, "--host", "0.0.0.0", "--allow-remote") as server:
        said = server.output()
        assert "--allow-remote" in said and "token is still required" in said
        assert f"http://{socket.gethostname()}:{server.port}/?token=" in said  # 0.0.0.0 is no address
        assert request(server.port, "/").status == 403
        assert request(server.port, "/", {"Host": f"groundstation.example:{server.port}"}).status == 403
        headers = {"Host": f"groundstation.example:{server.port}"}
        assert request(server.port, f"/?token={server.token}", headers).status == 303
        origin = "http://evil.example"
        cookie = {"Cookie": f"neurocf-tui-{server.port}={server.token}"}
        assert websocket_upgrade(server.port, "/ws", origin, cookie).status == 403


def test_the_tab_runs_the_tui_with_the_same_options(tmp_path):
    args = build_parser().parse_args(
        ["tui", "--web", "--uri", "udp://127.0.0.1:19850", "--timeout", "3", "--data", str(tmp_path)]
    )
    command = _tui_command(args)
    # `groundstation tui --web-session` (it lands when the tab goes away), with the simulator's switches
    assert command[1:5] == ["-m", "groundstation.cli", "tui", "--web-session"]
    assert command[command.index("--uri") + 1] == "udp://127.0.0.1:19850"
    assert command[command.index("--timeout") + 1] == "3.0"
    assert command[command.index("--data") + 1] == str(tmp_path.resolve())
    assert "--web" not in command and "--host" not in command
