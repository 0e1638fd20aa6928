"""Messages posted to the app from worker and cflib threads (``post_message`` is thread-safe)."""

from __future__ import annotations

from textual.message import Message

from groundstation.app_services.live import LinkStatus
from neurocf_common.progress import ProgressEvent


class LinkUp(Message):
    def __init__(self, uri: str) -> None:
        super().__init__()
        self.uri = uri


class LinkDown(Message):
    """A connection failed (``link`` None) or the open ``link`` was lost."""

    def __init__(self, uri: str, reason: str, link: object | None = None) -> None:
        super().__init__()
        self.uri = uri
        self.reason = reason
        self.link = link


class LiveUpdate(Message):
    """The dashboard telemetry advanced: the status now and how many samples came since the last one."""

    def __init__(self, status: LinkStatus, new_samples: int) -> None:
        super().__init__()
        self.status = status
        self.new_samples = new_samples


class ConsoleText(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class Report(Message):
    """A line for the log pane; ``severity`` information, warning or error (errors also notify)."""

    def __init__(self, text: str, severity: str = "information") -> None:
        super().__init__()
        self.text = text
        self.severity = severity


class TaskProgress(Message):
    """A ProgressEvent of one long task (training, flashing, upload, flight, import, recording)."""

    def __init__(self, event: ProgressEvent) -> None:
        super().__init__()
        self.event = event
