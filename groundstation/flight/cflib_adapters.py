"""The flight runner's Commander and Telemetry (flight/runner.py) over a cflib link.

``CflibCommander`` sends the runner's commands through cflib's ``HighLevelCommander`` (absolute positions;
cflib prints its protocol-version warnings, which go to the log). ``SessionTelemetry`` hands the runner
the merged samples of a ``LogSession`` and the link's other events (battery, loss) since the last poll.
"""

from __future__ import annotations

from groundstation.crazyflie.link import cflib_output_to_log
from groundstation.telemetry.session import LogSession


class CflibCommander:
    """The runner's Commander over cflib's HighLevelCommander."""

    def __init__(self, cf) -> None:
        self._hlc = cf.high_level_commander

    def takeoff(self, absolute_height_m: float, duration_s: float) -> None:
        with cflib_output_to_log():  # cflib prints its protocol-version warnings
            self._hlc.takeoff(absolute_height_m, duration_s)

    def go_to(self, x: float, y: float, z: float, yaw: float, duration_s: float) -> None:
        with cflib_output_to_log():
            self._hlc.go_to(x, y, z, yaw, duration_s, relative=False)

    def land(self, absolute_height_m: float, duration_s: float) -> None:
        with cflib_output_to_log():
            self._hlc.land(absolute_height_m, duration_s)

    def stop(self) -> None:
        with cflib_output_to_log():
            self._hlc.stop()


class SessionTelemetry:
    """The runner's Telemetry over a LogSession (which also collects the link's other events)."""

    def __init__(self, session: LogSession) -> None:
        self._session = session

    def poll(self) -> tuple[list, list]:
        samples = self._session.pump()
        events, self._session.other_events = self._session.other_events, []
        return samples, events
