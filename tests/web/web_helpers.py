"""Helpers of the web TUI tests: ``groundstation tui --web`` (and ``groundstation sim serve``) as real
processes, raw HTTP requests that say exactly which headers they send, and a headless Chromium driven by
selenium that reads the terminal's text from the page's xterm.js buffer.

Timeouts here are hang guards only; every test asserts on what the server, the page or the simulator
reports, never on how long it took."""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

GROUNDSTATION = Path(sys.executable).with_name("groundstation")
URL_LINE = re.compile(r"http://(?P<host>[^/\s]+)/\?token=(?P<token>[A-Za-z0-9_-]+)")
HANG_GUARD_S = 120.0  # the TUI child imports torch and cflib: slow on a busy CI machine, never this slow


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def wait_until(predicate, what: str, timeout_s: float = HANG_GUARD_S, step_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    value = predicate()
    assert value, f"gave up waiting for {what} (hang guard {timeout_s:.0f} s)"
    return value


@dataclass
class WebServer:
    process: subprocess.Popen
    port: int
    token: str
    out_path: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    def output(self) -> str:
        return self.out_path.read_text(errors="replace")


def isolated_env(tmp_path: Path) -> dict[str, str]:
    """The environment of a process under test: its URI history and caches in tmp_path."""
    env = dict(os.environ)
    env["XDG_CONFIG_HOME"] = str(tmp_path / "config")
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    return env


@contextlib.contextmanager
def web_server(tmp_path: Path, *extra: str):
    """``groundstation tui --web`` on a free port until the block ends (then SIGTERM: it lands and quits)."""
    port = free_port()
    out_path = tmp_path / f"web-{port}.out"
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    with out_path.open("w") as out:
        process = subprocess.Popen(
            [str(GROUNDSTATION), "tui", "--web", "--port", str(port), "--data", str(data), *extra],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=isolated_env(tmp_path),
        )
    try:
        match = wait_until(
            lambda: process.poll() is None and URL_LINE.search(out_path.read_text()),
            "the server to print its URL",
        )
        server = WebServer(process, port, match["token"], out_path)
        wait_until(lambda: _answers(port), "the server to accept connections")
        yield server
    finally:
        stop_process(process, signal.SIGTERM)


def _answers(port: int) -> bool:
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=1):
        return True
    return False


def stop_process(process: subprocess.Popen, sig: int) -> int:
    if process.poll() is None:
        process.send_signal(sig)
        try:
            process.wait(timeout=HANG_GUARD_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


def request(port: int, path: str, headers: dict[str, str] | None = None) -> http.client.HTTPResponse:
    """One GET with exactly these headers (plus Host, unless given), the body read."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    headers = dict(headers or {})
    connection.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
    if "Host" not in headers:
        connection.putheader("Host", f"127.0.0.1:{port}")
    for name, value in headers.items():
        connection.putheader(name, value)
    connection.endheaders()
    response = connection.getresponse()
    response.body = response.read()  # type: ignore[attr-defined]
    connection.close()
    return response


def websocket_upgrade(port: int, path: str, origin: str | None, extra: dict[str, str] | None = None):
    """A WebSocket upgrade request as a browser sends it; the response (101 means accepted)."""
    headers = {
        "Upgrade": "websocket",
        "Connection": "Upgrade",
        "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
        "Sec-WebSocket-Version": "13",
        **(extra or {}),
    }
    if origin is not None:
        headers["Origin"] = origin
    return request(port, path, headers)


# --------------------------------------------------------------------------- the simulator
@dataclass
class SimServer:
    process: subprocess.Popen
    uri: str
    log_path: Path

    def states(self) -> list[dict]:
        lines = self.log_path.read_text().splitlines() if self.log_path.exists() else []
        states = []
        for line in lines:
            with contextlib.suppress(ValueError):  # the last line may be half written
                states.append(json.loads(line))
        return states


@contextlib.contextmanager
def sim_server(tmp_path: Path):
    """``groundstation sim serve`` (stock firmware) on a free UDP port, logging its state."""
    port = free_port(socket.SOCK_DGRAM)
    log_path = tmp_path / "sim-state.jsonl"
    out_path = tmp_path / "sim.out"
    with out_path.open("w") as out:
        process = subprocess.Popen(
            [str(GROUNDSTATION), "sim", "serve", "--port", str(port), "--state-log", str(log_path)],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=isolated_env(tmp_path),
        )
    try:
        wait_until(lambda: "serving simulated Crazyflie" in out_path.read_text(), "the simulator to serve")
        yield SimServer(process, f"udp://127.0.0.1:{port}", log_path)
    finally:
        stop_process(process, signal.SIGINT)


# --------------------------------------------------------------------------- the browser
CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1280,860",
)
# Records the page's xterm.js Terminal objects as textual.js creates them (it keeps them to itself):
# the first object given a `terminal` property that has a `buffer` is the one on the page.
CAPTURE_TERMINAL = """
window.__terminals = [];
Object.defineProperty(Object.prototype, 'terminal', {
  configurable: true,
  set(value) {
    Object.defineProperty(this, 'terminal', {value, writable: true, configurable: true, enumerable: true});
    if (value && value.buffer) window.__terminals.push(value);
  },
});
"""
READ_TERMINAL = """
const t = (window.__terminals || [])[0];
if (!t) return null;
const buffer = t.buffer.active, lines = [];
for (let i = 0; i < buffer.length; i++) lines.push(buffer.getLine(i).translateToString(true));
return lines.join(String.fromCharCode(10));
"""


def require_browser():
    """Skip (with the reason) where Chromium, its driver or selenium is missing; CI installs them."""
    if CHROMIUM is None or CHROMEDRIVER is None:
        pytest.skip("the browser tests need Debian's chromium and chromium-driver (apt-get install them)")
    return pytest.importorskip("selenium.webdriver", reason="the browser tests need selenium (.[dev])")


@contextlib.contextmanager
def chromium(tmp_path: Path):
    webdriver = require_browser()
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'chromium-profile'}")
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        capture_terminals(driver)
        yield driver
    finally:
        driver.quit()


def capture_terminals(driver) -> None:
    """Record the terminals of the pages this tab loads from now on (once per tab: CDP is per tab)."""
    driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": CAPTURE_TERMINAL})


def open_tab(driver, url: str) -> str:
    """A new tab showing ``url``, its terminal captured; returns its handle."""
    driver.switch_to.new_window("tab")
    capture_terminals(driver)
    driver.get(url)
    return driver.current_window_handle


def terminal_text(driver) -> str:
    return driver.execute_script(READ_TERMINAL) or ""


def wait_for_text(driver, text: str, timeout_s: float = HANG_GUARD_S) -> str:
    def seen() -> str | None:
        screen = terminal_text(driver)
        return screen if text in screen else None

    return wait_until(seen, f"{text!r} on the page's terminal", timeout_s, step_s=0.2)


def press(driver, *keys: str) -> None:
    """Keys typed into the page's terminal (xterm.js's input element, focused as a click would)."""
    from selenium.webdriver.common.by import By

    driver.find_element(By.CSS_SELECTOR, ".xterm-helper-textarea").send_keys(*keys)


def click_text(driver, text: str) -> None:
    """A mouse click on the first cell of ``text`` where the terminal shows it."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    geometry = driver.execute_script(
        """
        const t = window.__terminals[0], buffer = t.buffer.active;
        const r = document.querySelector('.xterm-screen').getBoundingClientRect();
        for (let i = 0; i < t.rows; i++) {
          const col = buffer.getLine(buffer.viewportY + i).translateToString(true).indexOf(arguments[0]);
          if (col >= 0) return {row: i, col, rows: t.rows, cols: t.cols, w: r.width, h: r.height};
        }
        return null;
        """,
        text,
    )
    assert geometry, f"{text!r} is not on the page's terminal"
    cell_w, cell_h = geometry["w"] / geometry["cols"], geometry["h"] / geometry["rows"]
    x = (geometry["col"] + 0.5) * cell_w - geometry["w"] / 2  # selenium offsets from the element's centre
    y = (geometry["row"] + 0.5) * cell_h - geometry["h"] / 2
    screen = driver.find_element(By.CSS_SELECTOR, ".xterm-screen")
    ActionChains(driver).move_to_element_with_offset(screen, int(x), int(y)).click().perform()
