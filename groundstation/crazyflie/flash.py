"""Flashing the Crazyflie's own firmware (the patched ``cf2.bin``, or a release ``.zip``) over the radio,
through cflib's bootloader support (``cflib.bootloader.Bootloader``, cflib 0.1.34).

The sequence (what cflib sends, ``cflib/bootloader/cloader.py``):

1. warm boot: on the firmware's link, ``[0xFE, 0xFF]`` to CRTP port 15 channel 3 asks the nRF51 for its
   bootloader address; ``[0xFE, 0xF0, 0x00]`` reboots into the bootloader, which cflib reaches at
   ``radio://0/0/2M/B1<address>``; GetInfo (0x10) for the STM32 (0xFF) and the nRF51 (0xFE) gives page
   size, buffer pages, flash pages and the first firmware page.
2. per page: LoadBuffer (0x14) packets of ≤ 25 bytes fill the bootloader's RAM buffer; once
   ``buffer_pages`` pages are loaded (and after the last), WriteFlash (0x18) programs them and answers
   ``done``, ``error``.
3. ``[0xFE, 0xFF]``, ``[0xFE, 0xF0, 0x01]``: restart into the new firmware.

Care for a cut link: every failure (no bootloader, a WriteFlash without answer, a refused write, no
answer to the restart) ends in ``CfFlashError`` saying how far it got; success is reported only when
every write was acknowledged and the restart answered. A Crazyflie cut off mid-flash stays in its
bootloader (the firmware is incomplete and not started), so flashing again is always possible.
Only the Crazyflie's own MCUs are flashed (``stm32`` / ``nrf51`` targets); deck firmware in a release
zip is skipped (the SNN deck has its own: ``groundstation deck flash-firmware``).
"""

from __future__ import annotations

import json
import threading
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from groundstation.crazyflie.link import cflib_output_to_log, ensure_drivers
from neurocf_common.errors import UserFacingError

STM32_MAX_IMAGE = 1024 * 1024


class CfFlashError(UserFacingError):
    """The firmware was not (completely) flashed; the message says where it stopped and what to do."""


@dataclass(frozen=True)
class FlashImage:
    path: Path
    kind: str  # "bin" or "zip"
    targets: tuple[tuple[str, str], ...]  # (platform, target) pairs to flash
    size: int


@dataclass(frozen=True)
class FlashProgress:
    message: str
    percent: int


def inspect_image(path: Path) -> FlashImage:
    """Check the file before anything touches the Crazyflie."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise CfFlashError(f"cannot read {path}: {exc.strerror}") from exc
    if zipfile.is_zipfile(path):
        try:
            with zipfile.ZipFile(path) as bundle:
                manifest = json.loads(bundle.read("manifest.json"))
            files = manifest["files"].values()
            targets = set()
            for meta in files:
                names = meta["target"] if isinstance(meta["target"], list) else [meta["target"]]
                targets |= {(meta["platform"], name) for name in names if meta["platform"] != "deck"}
        except (KeyError, ValueError, TypeError, AttributeError, zipfile.BadZipFile) as exc:
            raise CfFlashError(f"{path}: not a Crazyflie release zip (manifest.json: {exc})") from exc
        if not targets:
            raise CfFlashError(f"{path}: the zip holds no Crazyflie (stm32/nrf51) firmware")
        return FlashImage(path, "zip", tuple(sorted(targets)), size)
    if path.suffix != ".bin":
        raise CfFlashError(f"{path}: expected the firmware as .bin (cf2.bin) or a release .zip")
    if not 0 < size <= STM32_MAX_IMAGE:
        raise CfFlashError(f"{path}: {size} bytes is not an STM32 firmware image (1 byte to 1 MiB)")
    return FlashImage(path, "bin", (("cf2", "stm32"),), size)


def flash_crazyflie(
    uri: str,
    image_path: Path,
    progress: Callable[[FlashProgress], None] | None = None,
    cancel: threading.Event | None = None,
    bootloader_factory=None,
) -> FlashImage:
    """Warm-boot the Crazyflie at ``uri`` into its bootloader, flash ``image_path``, restart it."""
    from cflib.bootloader import Bootloader, Target

    image = inspect_image(image_path)
    ensure_drivers()
    loader = (bootloader_factory or Bootloader)(uri)
    last = {"percent": 0, "message": "connecting to the bootloader"}

    def on_progress(message: str, percent: int) -> None:
        last.update(percent=int(percent), message=message)
        if progress is not None:
            progress(FlashProgress(message, int(percent)))

    loader.progress_cb = on_progress
    loader.terminate_flashing_cb = (lambda: cancel.is_set()) if cancel is not None else None
    try:
        with cflib_output_to_log():
            try:
                started = loader.start_bootloader(warm_boot=True)
            except Exception as exc:  # noqa: BLE001 - cflib raises bare Exceptions and AttributeErrors
                raise CfFlashError(
                    f"cannot reach the Crazyflie at {uri} to start its bootloader: {exc}"
                ) from exc
            if not started:
                raise CfFlashError(
                    f"no answer from the Crazyflie's bootloader via {uri}: is it on, in range, and is the "
                    "URI right? Nothing was written"
                )
            targets = [Target(platform, name, "fw", [], []) for platform, name in image.targets]
            try:
                loader.flash(str(image.path), targets)
            except Exception as exc:  # noqa: BLE001 - cflib signals every failure with a bare Exception
                stopped = last["message"] or "flashing"
                why = str(exc) or "the Crazyflie stopped answering (link lost?)"
                raise CfFlashError(
                    f"flashing {image.path.name} failed at {last['percent']} % ({stopped}): {why}. The "
                    "firmware is incomplete; the Crazyflie stays in its bootloader: flash it again "
                    "(a power cycle while holding the button also enters the bootloader)"
                ) from exc
            if not loader.reset_to_firmware(boot_delay=0.0):
                raise CfFlashError(
                    f"{image.path.name} was written, but the Crazyflie did not answer the restart into the "
                    "new firmware; power-cycle it, and flash again if it does not start"
                )
    finally:
        try:
            loader.close()
        except Exception:  # noqa: BLE001,S110 - the link may already be gone; closing is best effort
            pass
    on_progress("restarted into the new firmware", 100)
    return image
