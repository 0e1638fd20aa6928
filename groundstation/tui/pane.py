"""What every tab's pane shares: reporting through messages, and how a failed worker is shown.

Workers are Textual's own (``@work(thread=True, exit_on_error=False, ...)``): a worker's failure ends in
its ``Worker.StateChanged`` (state ERROR), which reaches only the node that ran it. ``Pane`` and the app
turn it into a ``Report`` with ``failure_report``: a ``UserFacingError`` is its message on one line; any
other exception is a bug, shown as such (a line that says so, with the traceback under it in the Log tab
and in the ``logging`` log, and the line in ``app.bugs``, which the tests check), never swallowed. The
app keeps running either way, since a Crazyflie may be in the air.

A pane reports with ``self.report(...)``: a ``Report`` message that bubbles up to the app. During
shutdown, when the app no longer handles messages, it is dropped rather than written into a Log tab
that may already be gone.
"""

from __future__ import annotations

import logging
import traceback

from textual import on
from textual.containers import Vertical
from textual.worker import Worker, WorkerState

from groundstation.tui.messages import Report
from neurocf_common.errors import UserFacingError

logger = logging.getLogger(__name__)


def failure_report(worker: Worker) -> tuple[Report, bool]:
    """The Report for a worker that ended in ERROR, and whether it is a bug (not a UserFacingError)."""
    error = worker.error
    if isinstance(error, UserFacingError):
        return Report(f"{worker.name}: {error}", "error"), False
    logger.error("bug: the %s worker failed", worker.name, exc_info=error)
    text = f"{worker.name} failed (a bug; its traceback is in the Log tab): {type(error).__name__}: {error}"
    detail = "".join(traceback.format_exception(error)).rstrip()
    return Report(text, "error", detail), True


class Pane(Vertical):
    """A tab's content: its workers' failures and its reports go to the app as ``Report`` messages."""

    def report(self, text: str, severity: str = "information") -> None:
        self.post_message(Report(text, severity))

    @on(Worker.StateChanged)
    def _report_failed_worker(self, event: Worker.StateChanged) -> None:
        if event.state is WorkerState.ERROR and event.worker.exit_on_error is False:
            report, bug = failure_report(event.worker)
            if bug:
                self.app.bugs.append(report.text)
            self.post_message(report)
