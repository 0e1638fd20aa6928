"""Finding the deck's USB serial port: the Teensy 4.0 enumerates as a CDC-ACM device with PJRC's
USB VID:PID 16C0:0483 ("USB Serial"). ``--port`` always wins; without it exactly one such device must be
present, otherwise the error lists what was found so the user can pick one."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from groundstation.crazyflie.simulator_access import NO_SIMULATOR, SimulatorAccess
from neurocf_common.errors import UserFacingError

TEENSY_VID = 0x16C0
TEENSY_SERIAL_PID = 0x0483


@dataclass(frozen=True)
class SerialPortInfo:
    device: str
    vid: int | None
    pid: int | None
    description: str = ""


def list_serial_ports() -> list[SerialPortInfo]:
    """Every serial port pyserial can see, reduced to what the choice needs."""
    from serial.tools import list_ports

    return [SerialPortInfo(p.device, p.vid, p.pid, p.description or "") for p in list_ports.comports()]


def teensy_ports(ports: Iterable[SerialPortInfo]) -> list[SerialPortInfo]:
    return [p for p in ports if (p.vid, p.pid) == (TEENSY_VID, TEENSY_SERIAL_PID)]


def choose_deck_port(
    port: str | None,
    ports: Iterable[SerialPortInfo] | None = None,
    simulator: SimulatorAccess | None = None,
) -> str:
    """``port`` when given; else the one Teensy serial port present (UserFacingError if none or several).
    ``sim://N`` names the USB pty of the simulated deck on the simulated Crazyflie N of ``simulator``
    (``groundstation --sim-deck``; the TUI and in-process callers share that fleet)."""
    if port and port.startswith("sim://"):
        if simulator is None:
            raise UserFacingError(f"--port {port}: {NO_SIMULATOR}")
        return simulator.deck_port(port)
    if port:
        return port
    candidates = teensy_ports(list_serial_ports() if ports is None else ports)
    if len(candidates) == 1:
        return candidates[0].device
    if not candidates:
        raise UserFacingError(
            f"no SNN deck found: no USB serial device with VID:PID {TEENSY_VID:04X}:{TEENSY_SERIAL_PID:04X} "
            "(Teensy USB Serial); plug the deck's USB in, or name the port with --port"
        )
    names = ", ".join(p.device for p in candidates)
    raise UserFacingError(f"several Teensy serial ports ({names}): choose the deck with --port")
