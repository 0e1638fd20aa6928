"""Fixtures of the TUI tests. The helpers themselves live in ``tui_helpers`` (a name no other test folder
uses), so that ``from tui_helpers import ...`` never finds another folder's conftest first."""

from tui_helpers import make_app, patched_sim_uri  # noqa: F401 (fixtures, found by pytest here)
