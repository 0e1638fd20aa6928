"""The one exception type whose message is meant for a person.

Core code raises ``UserFacingError`` (or a subclass) when input is bad: a corrupt log, a wrong weight
file, a dataset at the wrong rate. The message says which file or value is wrong and what to do. The CLI
prints it on one line and exits with status 2; the TUI shows it as a notification. Anything else that
escapes is a bug and keeps its traceback.
"""

from __future__ import annotations


class UserFacingError(Exception):
    """An error caused by input or environment, explained in words for the user."""
