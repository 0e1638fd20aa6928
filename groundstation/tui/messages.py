"""Messages that reach the app from worker and cflib threads (``post_message`` is thread-safe), or bubble up
to it from the panes."""

from __future__ import annotations

from pathlib import Path

from textual.message import Message

from groundstation.app_services.live import DashboardTelemetry, LinkStatus
from groundstation.crazyflie.link import Link
from neurocf_common.cancel import CancelToken
from neurocf_common.progress import ProgressEvent


class LinkUp(Message):
    """The connect worker opened ``link`` and started its dashboard ``telemetry``; the app takes both over
    on the UI thread. ``session`` is the token of this connection (cancelled: the link is no longer
    wanted, and its worker closes it)."""

    def __init__(self, link: Link, telemetry: DashboardTelemetry, session: CancelToken) -> None:
        super().__init__()
        self.link = link
        self.telemetry = telemetry
        self.session = session


class LinkDown(Message):
    """The connection of ``session`` failed or its link was lost (its worker closes what was open)."""

    def __init__(self, uri: str, reason: str, session: CancelToken) -> None:
        super().__init__()
        self.uri = uri
        self.reason = reason
        self.session = session


class LiveUpdate(Message):
    """The dashboard telemetry advanced: the status now and how many samples came since the last one."""

    def __init__(self, status: LinkStatus, new_samples: int, session: CancelToken) -> None:
        super().__init__()
        self.status = status
        self.new_samples = new_samples
        self.session = session


class ConsoleText(Message):
    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text


class Report(Message):
    """A line for the log pane; ``severity`` information, warning or error (errors also notify);
    ``detail`` (a bug's traceback) goes under the line in the Log tab only."""

    def __init__(self, text: str, severity: str = "information", detail: str = "") -> None:
        super().__init__()
        self.text = text
        self.severity = severity
        self.detail = detail


class TaskProgress(Message):
    """A ProgressEvent of one long task (training, flashing, upload, flight, import, recording)."""

    def __init__(self, event: ProgressEvent) -> None:
        super().__init__()
        self.event = event


class WeightsExported(Message):
    """The Training tab wrote a weights blob; the Deck tab offers it for upload."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path
