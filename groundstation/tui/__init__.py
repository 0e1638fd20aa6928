"""The Textual TUI: a thin layer over the core (link, telemetry, flight tests, datasets, training, deck).

The only package of the project that imports Textual. ``GroundStationApp`` (app.py) holds the link and
the long-running tasks; each tab is a pane module under ``panes/`` that calls the same core functions the
CLI calls. Layout and keys: docs/tui.md.
"""
