"""``groundstation deck status|upload|mode|stats|log-start|log-stop|download-log|log-csv|reboot-bootloader|
parity``: the deck client over USB (docs/deck-client.md) and the core-vs-reference parity check.

Every command that talks to the deck takes ``--port``; without it the one Teensy USB serial port
(VID:PID 16C0:0483) is used."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from groundstation.deck import decklog, parity
from groundstation.deck.ports import choose_deck_port
from groundstation.deck.upload import upload_verified
from groundstation.deck.weights import DeckWeights, deck_weights
from neurocf_common.errors import UserFacingError
from neurocf_common.protocols import usb
from neurocf_common.protocols.usb_client import DeckClient

MODES = {name: code for code, name in usb.MODE_NAMES.items()}


def register(deck_subparsers: argparse._SubParsersAction) -> None:
    def add(name: str, help_text: str, handler) -> argparse.ArgumentParser:
        parser = deck_subparsers.add_parser(name, help=help_text)
        parser.add_argument("--port", help="the deck's USB serial port (default: the one Teensy found)")
        parser.add_argument("--timeout", type=float, default=1.0, help="seconds to wait per answer (1)")
        parser.set_defaults(handler=handler)
        return parser

    add("status", "identity, mode, active weights and counters of the deck", _status).add_argument(
        "--json", action="store_true", help="one JSON object"
    )
    up = add("upload", "upload weights (model directory or .snnw), verify by read-back, switch", _upload)
    up.add_argument("model", metavar="MODEL", help="a --model spec naming a spiking network")
    mode = add("mode", "select run, bypass (shadow) or standby", _mode)
    mode.add_argument("mode", choices=sorted(MODES))
    stats = add("stats", "the deck's counters (UART frames, timing, steps)", _stats)
    stats.add_argument("--json", action="store_true", help="one JSON object")
    stats.add_argument("--reset", action="store_true", help="zero the counters after printing them")
    start = add("log-start", "start (and clear) the deck's flight log", _log_start)
    start.add_argument("--decimation", type=int, default=1, help="keep every n-th step (1)")
    add("log-stop", "stop the deck's flight log", _log_stop)
    down = add("download-log", "download the deck's flight log into a .decklog file", _download_log)
    down.add_argument("--out", type=Path, required=True, metavar="FILE", help="the .decklog file to write")
    down.add_argument("--csv", type=Path, metavar="FILE", help="also write it as CSV")
    add("reboot-bootloader", "reboot the Teensy into its bootloader (for flash-firmware)", _reboot)

    to_csv = deck_subparsers.add_parser("log-csv", help="turn a downloaded .decklog file into CSV")
    to_csv.add_argument("decklog", type=Path, metavar="FILE.decklog")
    to_csv.add_argument("--out", type=Path, required=True, metavar="FILE.csv")
    to_csv.set_defaults(handler=_log_csv)

    par = deck_subparsers.add_parser(
        "parity", help="run the C++ core and the Python reference on a log's wire inputs and compare"
    )
    par.add_argument("--model", help="a spiking network (default: models/default)")
    par.add_argument("--log", type=Path, required=True, metavar="USDLOG", help="a usdlog file or dataset")
    par.add_argument("--steps", type=int, default=parity.DEFAULT_STEPS, help="steps from the start (10000)")
    par.add_argument("--json", action="store_true", help="one JSON object")
    par.set_defaults(handler=_parity)


def _open(args: argparse.Namespace) -> DeckClient:
    return DeckClient.open(choose_deck_port(args.port, simulator=args.simulator), timeout_s=args.timeout)


def _status(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        ident, stats = deck.identify(), deck.stats()
    if args.json:
        print(json.dumps({"identity": _jsonable(ident.__dict__), "stats": stats.__dict__}))
        return 0
    slot = "default (compiled in)" if ident.active_slot == usb.SLOT_DEFAULT else "stored"
    print(
        f"firmware {ident.firmware[0]}.{ident.firmware[1]}  USB v{ident.usb_version}"
        f"  UART v{ident.uart_version}"
    )
    print(f"compiled shape P, I, D = {tuple(ident.n_units)}  largest blob {ident.max_blob_size} bytes")
    print(f"mode {usb.MODE_NAMES.get(ident.mode, ident.mode)}  weights {slot}  generation {ident.generation}")
    print(f"runs {ident.weights_text}")
    print(f"blob {ident.blob_size} bytes  CRC 0x{ident.blob_crc:08X}  model id {ident.model_id.hex()}")
    print(
        f"Crazyflie link {'up' if ident.link_up else 'down'}  logging {'on' if ident.logging else 'off'}"
        f"  upload {'in progress' if ident.uploading else 'idle'}"
    )
    print(f"steps {stats.steps}  UART frames good {stats.frames_good} bad {stats.frames_bad}  uptime "
          f"{stats.uptime_ms / 1000:.1f} s")  # fmt: skip
    return 0


def _jsonable(values: dict) -> dict:
    return {k: (v.hex() if isinstance(v, bytes) else v) for k, v in values.items()}


def _progress_bar(label: str):
    tty = sys.stderr.isatty()
    shown = {"quarter": -1}

    def show(done: int, total: int) -> None:
        fraction = done / total if total else 1.0
        if not tty:  # a log file gets four lines, not hundreds
            quarter = int(fraction * 4)
            if quarter == shown["quarter"]:
                return
            shown["quarter"] = quarter
        bar = "#" * int(fraction * 30)
        end = "\n" if not tty or done >= total else ""
        print(f"\r{label} [{bar:<30}] {fraction * 100:5.1f} % {done}/{total} bytes", end=end, file=sys.stderr)

    return show


def _upload(args: argparse.Namespace) -> int:
    weights: DeckWeights = deck_weights(args.model)
    with _open(args) as deck:
        report = upload_verified(deck, weights, progress=_progress_bar("upload"))
    print(
        f"uploaded {weights.name} ({report.size} bytes, CRC 0x{report.blob_crc:08X}) to slot {report.slot}, "
        f"generation {report.generation}; read back and verified, now active"
    )
    return 0


def _mode(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        deck.set_mode(MODES[args.mode])
        now = deck.identify().mode
    print(f"deck mode: {usb.MODE_NAMES.get(now, now)}")
    return 0


def _stats(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        stats = deck.stats()
        if args.reset:
            deck.reset_stats()
    if args.json:
        print(json.dumps(stats.__dict__))
    else:
        for name, value in stats.__dict__.items():
            print(f"{name:16s} {value}")
    return 0


def _log_start(args: argparse.Namespace) -> int:
    if args.decimation < 1 or args.decimation > 255:
        raise UserFacingError(f"--decimation must be 1..255, not {args.decimation}")
    with _open(args) as deck:
        capacity = deck.log_start(args.decimation)
    print(f"deck log started: {capacity} records, every {args.decimation}. step")
    return 0


def _log_stop(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        deck.log_stop()
    print("deck log stopped")
    return 0


def _download_log(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        log = decklog.download(deck)
    decklog.write_decklog(log, args.out)
    lost = f", {log.lost} overwritten before they were read" if log.lost else ""
    print(f"wrote {len(log.records)} records (from index {log.first_index}{lost}) to {args.out}")
    if args.csv:
        decklog.write_csv(log, args.csv)
        print(f"wrote {args.csv}")
    return 0


def _log_csv(args: argparse.Namespace) -> int:
    n = decklog.write_csv(decklog.read_decklog(args.decklog), args.out)
    print(f"wrote {n} records to {args.out}")
    return 0


def _reboot(args: argparse.Namespace) -> int:
    with _open(args) as deck:
        deck.reboot_to_bootloader()
    print("the deck is rebooting into the Teensy bootloader")
    return 0


def _parity(args: argparse.Namespace) -> int:
    if args.steps < 1:
        raise UserFacingError(f"--steps must be at least 1, not {args.steps}")
    weights = deck_weights(args.model)
    inputs = parity.log_wire_inputs(args.log, args.steps)
    result = parity.parity(weights.params, weights.blob, inputs)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(
            f"{weights.name} on {args.log}: {result.steps} steps, {result.spike_mismatch_steps} with "
            f"differing spike counts, {result.output_mismatch_steps} with differing terms, largest term "
            f"difference "
            f"{result.max_abs_output_diff}"
        )
    return 0 if result.spike_mismatch_steps == 0 and result.max_abs_output_diff == 0 else 1
