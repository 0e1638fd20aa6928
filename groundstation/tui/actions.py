"""Every action of the TUI in one table: its key, its name in the command palette and footer, and help.

The app builds its key bindings, its command-palette entries and its help screen from ``ACTIONS``, so
the three never disagree."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Action:
    action: str  # the App.action_* method, with its arguments as Textual writes them
    title: str
    help: str
    key: str = ""
    show: bool = True  # in the footer


TABS = (
    ("connect", "Connect"),
    ("dashboard", "Dashboard"),
    ("datasets", "Datasets"),
    ("training", "Training"),
    ("deck", "Deck"),
    ("flight", "Flight tests"),
    ("parameters", "Parameters"),
    ("console", "Console"),
    ("log", "Log"),
)

ACTIONS = (
    Action("abort", "ABORT flight", "land now (press again to stop the motors)", "space,escape"),
    Action("show_help", "Help", "keys, tabs and what each does", "f1"),
    *(
        Action(f"show_tab('{tab}')", f"Go to {title}", f"switch to the {title} tab", str(n), show=False)
        for n, (tab, title) in enumerate(TABS, start=1)
    ),
    Action("scan", "Scan", "list radio, USB, UDP and simulated Crazyflies", "f5"),
    Action("connect", "Connect", "open the link to the URI in the Connect tab", "f6"),
    Action("disconnect", "Disconnect", "close the link", "f7"),
    Action("axis('roll')", "Dashboard: roll", "plot the roll axis", "r", show=False),
    Action("axis('pitch')", "Dashboard: pitch", "plot the pitch axis", "p", show=False),
    Action("axis('yaw')", "Dashboard: yaw", "plot the yaw axis", "y", show=False),
    Action("record_toggle", "Record", "start or stop recording a dataset from the live link", "f8"),
    Action("import_usd", "Import µSD log", "convert the µSD log named in the Datasets tab", show=False),
    Action("train_start", "Start training", "train on the chosen datasets", show=False),
    Action("train_cancel", "Cancel training", "stop training, keep the best model so far", show=False),
    Action("deck_status", "Deck status", "read the deck's identity and statistics", show=False),
    Action("fly", "Fly", "run the flight test: the chosen sequence with the chosen controller", "f9"),
    Action("command_palette", "Command palette", "search every action", "ctrl+p"),
    Action("quit", "Quit", "land a flight, close a recording, close the link, leave", "ctrl+q"),
)
