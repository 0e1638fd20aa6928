"""Start and stop ``deck_sim`` (the deck's app logic on the host; ``deck_firmware/host/deck_sim.cpp``).

``deck_sim`` prints one JSON line when ready: the ptys of its UART and USB serial, its flash file and its
clock mode. ``DeckSim`` waits for that line and exposes the paths; it stops the process on ``stop()`` or
on leaving the ``with`` block (and the process also dies with its parent).
"""

from __future__ import annotations

import json
import select
import subprocess
from dataclasses import dataclass
from pathlib import Path

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import DECK_SIM


class DeckSimError(UserFacingError):
    """deck_sim is missing or did not start."""


@dataclass
class DeckSim:
    process: subprocess.Popen
    uart: str
    usb: str
    flash: Path
    clock: str

    @classmethod
    def start(
        cls,
        flash: Path,
        lockstep_us: int | None = None,
        link_timeout_ms: int | None = None,
        binary: Path = DECK_SIM,
        timeout_s: float = 10.0,
    ) -> DeckSim:
        if not binary.is_file():
            raise DeckSimError(f"{binary} is missing: build it with `make -C deck_firmware host`")
        cmd = [str(binary), "--flash", str(flash)]
        if lockstep_us:
            cmd += ["--lockstep", str(lockstep_us)]
        if link_timeout_ms:
            cmd += ["--link-timeout-ms", str(link_timeout_ms)]
        process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ready, _, _ = select.select([process.stdout], [], [], timeout_s)
        line = process.stdout.readline() if ready else ""
        try:
            info = json.loads(line)
        except json.JSONDecodeError:
            process.kill()
            _, err = process.communicate(timeout=5)
            raise DeckSimError(f"deck_sim did not start: {err.strip() or 'no ready line'}") from None
        return cls(process, info["uart"], info["usb"], Path(info["flash"]), info["clock"])

    def events(self, timeout_s: float = 0.0) -> list[dict]:
        """JSON event lines printed since the ready line (e.g. reboots)."""
        out = []
        while select.select([self.process.stdout], [], [], timeout_s)[0]:
            line = self.process.stdout.readline()
            if not line:
                break
            out.append(json.loads(line))
            timeout_s = 0.0
        return out

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream:
                stream.close()

    def __enter__(self) -> DeckSim:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()
