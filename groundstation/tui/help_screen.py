"""The help screen: every key and action from the one action table, and what each tab is for."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from groundstation.tui.actions import ACTIONS, TABS

TAB_HELP = {
    "connect": "scan for Crazyflies, type or pick a URI, connect (sim://0 is the simulator)",
    "dashboard": "link, battery, flight state, SNN or PID; live rate and P/I/D plots (r, p, y pick the axis)",
    "datasets": "record from the live link, import µSD logs, browse datasets and their manifests",
    "training": "choose datasets and a config, train, watch the loss, see the evaluation, export",
    "deck": "the SNN deck: versions, slot, CRC, statistics; flash firmware, upload weights, download log",
    "flight": "pre-flight checklist, fly a sequence with SNN or PID, abort with space, results table",
    "parameters": "browse, search, set and persistently store the Crazyflie's parameters",
    "console": "the firmware's console output",
    "log": "what the ground station did, with every warning and error",
}


def help_text() -> str:
    lines = ["Keys (also in the command palette, ctrl+p)", ""]
    for action in ACTIONS:
        lines.append(f"  {action.key or '-':>8}  {action.title}: {action.help}")
    lines += ["", "Tabs", ""]
    for number, (tab, title) in enumerate(TABS, start=1):
        lines.append(f"  {number}  {title}: {TAB_HELP[tab]}")
    lines += ["", "escape or q closes this help"]
    return "\n".join(lines)


class HelpScreen(ModalScreen):
    BINDINGS = [Binding("escape", "dismiss", "close"), Binding("q", "dismiss", "close")]

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help-box"):
            yield Static(help_text(), id="help-text", markup=False)
