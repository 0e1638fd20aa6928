"""The CRTP responder of one simulated Crazyflie: packets in, packets out, by port.

``handle(packet)`` answers one packet from the client the way the firmware's port tasks do (each port's
module documents its bytes); ``poll()`` returns what the Crazyflie sends on its own: log data whose period
boundary the simulator clock has passed, console text, app-channel packets. Both are called from one
thread (the link's service thread); the simulator steps on another and guards itself.

Time is the simulator's: ``now_ms = floor(sim.time_s * 1000)``. When the simulator has a ``lock``
(sim-fw's re-entrant lock, held by ``step`` for one tick), it is held while a packet is handled and while
log blocks are sampled, so one log packet's values are one instant and a parameter write lands between
two ticks.
"""

from __future__ import annotations

import contextlib
import threading
from collections import deque

from crazyflie_sim.crtp import commander_service, platform_service
from crazyflie_sim.crtp.commander_service import CommanderState
from crazyflie_sim.crtp.log_service import LogService
from crazyflie_sim.crtp.packets import Packet, Port, is_null
from crazyflie_sim.crtp.param_service import ParamService
from crazyflie_sim.crtp.target import SimTarget


class CrtpResponder:
    def __init__(self, sim: SimTarget) -> None:
        self.sim = sim
        self.log = LogService(sim.variables)
        self.param = ParamService(sim.variables)
        self.commander = CommanderState()
        self._app_outbox: deque[bytes] = deque(maxlen=256)
        self._app_lock = threading.Lock()
        self.app_truncated = 0
        sim.appchannel_sink = self._appchannel_send

    def now_ms(self) -> int:
        return int(self.sim.time_s * 1000.0)

    def _appchannel_send(self, data: bytes) -> None:
        if len(data) > 30:
            self.app_truncated += 1
        with self._app_lock:
            self._app_outbox.append(bytes(data[:30]))

    def _sim_lock(self):
        lock = getattr(self.sim, "lock", None)
        return lock if lock is not None else contextlib.nullcontext()

    def handle(self, packet: Packet) -> list[Packet]:
        if is_null(packet):
            return []
        with self._sim_lock():
            return self._route(packet)

    def _route(self, packet: Packet) -> list[Packet]:
        port, sim, state = packet.port, self.sim, self.commander
        if port == Port.LINK:
            return platform_service.handle_link(packet)
        if port == Port.PLATFORM:
            return platform_service.handle_platform(sim, packet)
        if port == Port.LOG:
            return self.log.handle(packet, self.now_ms())
        if port == Port.PARAM:
            return self.param.handle(packet)
        if port == Port.MEM:
            return platform_service.handle_mem(packet)
        if port == Port.SUPERVISOR:
            return platform_service.handle_supervisor(sim, packet)
        if port == Port.SETPOINT:
            return commander_service.handle_rpyt(sim, state, packet)
        if port == Port.SETPOINT_GENERIC:
            return commander_service.handle_generic(sim, state, packet)
        if port == Port.SETPOINT_HL:
            return commander_service.handle_high_level(sim, state, packet)
        if port == Port.LOCALIZATION:
            return commander_service.handle_localization(sim, state, packet)
        return []

    def poll(self) -> list[Packet]:
        with self._sim_lock():
            out = self.log.due_packets(self.now_ms())
        text = platform_service.console_text(self.sim.console_lines())
        out += platform_service.console_packets(text)
        with self._app_lock:
            while self._app_outbox:
                out.append(platform_service.appchannel_packet(self._app_outbox.popleft()))
        return out

    def seconds_to_next_log(self) -> float | None:
        due = self.log.next_due_ms()
        return None if due is None else max(0.0, (due - self.now_ms()) / 1000.0)

    def client_lost(self) -> None:
        """The firmware stops and frees every log block once the link is gone (logRunBlock)."""
        self.log.reset()
