"""``groundstation sim serve``: simulated Crazyflies on udp://127.0.0.1:19850, 19851, ... for cflib.

Each simulated Crazyflie is a sim-fw ``SimCrazyflie`` (seed ``--seed + index``) served by a
``UdpCrtpServer`` on loopback only. Its ``RealtimeRunner`` starts when its first client attaches (cflib
and every script for it run on the wall clock), or at once with ``--realtime``. ``--state-log FILE``
appends what each Crazyflie does (its simulated time, height, vertical speed, whether the firmware drives
its motors), a JSON line each
``STATE_LOG_PERIOD_S`` of wall-clock time, so another program can watch a flight from outside.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from crazyflie_sim.crtp.udp_server import BASE_PORT, UdpCrtpServer
from neurocf_common.errors import UserFacingError

MAX_COUNT = 10  # cflib's scan probes ten ports
STATE_LOG_PERIOD_S = 0.05


def register(subparsers: argparse._SubParsersAction) -> None:
    sim_parser = subparsers.add_parser("sim", help="the simulated Crazyflie")
    sim_sub = sim_parser.add_subparsers(title="sim commands", metavar="SIMCOMMAND")
    serve = sim_sub.add_parser("serve", help="serve simulated Crazyflies to cflib over UDP (loopback)")
    serve.add_argument("--port", type=int, default=BASE_PORT, help=f"first UDP port (default {BASE_PORT})")
    serve.add_argument("--count", type=int, default=1, help="how many Crazyflies, on consecutive ports")
    serve.add_argument("--realtime", action="store_true", help="run in real time even with no client")
    serve.add_argument("--seed", type=int, default=0, help="seed of the first Crazyflie (then +1 each)")
    serve.add_argument(
        "--deck",
        action="store_true",
        help="flash the SNN firmware patch and put the simulated deck (deck_sim, real time) on its UART",
    )
    serve.add_argument(
        "--state-log",
        type=Path,
        default=None,
        metavar="FILE",
        help="append each Crazyflie's simulated time, z, vz and motors to FILE (JSON lines, 20 a second)",
    )
    serve.set_defaults(handler=run_serve)


class _LazyRunner:
    """Starts the simulator's realtime runner once, on the first client (or at once)."""

    def __init__(self, runner) -> None:
        self._runner = runner
        self._started = False
        self._lock = threading.Lock()

    def start(self, *_client) -> None:
        with self._lock:
            if not self._started:
                self._runner.start()
                self._started = True

    def stop(self) -> None:
        with self._lock:
            if self._started:
                self._runner.stop()


def _check_args(args: argparse.Namespace) -> None:
    if not 1 <= args.count <= MAX_COUNT:
        raise UserFacingError(
            f"--count must be between 1 and {MAX_COUNT} (cflib scans ten ports), not {args.count}"
        )
    if not 1024 <= args.port <= 65535 - args.count + 1:
        raise UserFacingError(f"--port {args.port}: choose a free port between 1024 and 65535")


def run_serve(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    _check_args(args)
    try:
        from crazyflie_sim.deck.bridge import DeckInTheLoop, default_weights
        from crazyflie_sim.firmware.crazyflie import SimCrazyflie
        from crazyflie_sim.firmware.sim_config import SimConfig
        from crazyflie_sim.sim_time import RealtimeRunner
    except ImportError as exc:
        raise UserFacingError(f"the simulated Crazyflie is not installed ({exc})") from exc
    stop = stop if stop is not None else threading.Event()
    log = None
    if getattr(args, "state_log", None) is not None:  # before anything starts: a bad path fails first
        try:
            log = args.state_log.open("a", encoding="utf-8")
        except OSError as exc:
            raise UserFacingError(f"--state-log {args.state_log}: {exc.strerror or exc}") from exc
    servers: list[UdpCrtpServer] = []
    runners: list[_LazyRunner] = []
    decks: list = []
    sims: list = []
    try:
        for index in range(args.count):
            sim = SimCrazyflie(SimConfig(teensy_deck=args.deck), seed=args.seed + index)
            sims.append(sim)
            if args.deck:
                decks.append(DeckInTheLoop.start(sim, mode="realtime", weights=default_weights()))
            runner = _LazyRunner(RealtimeRunner(sim))
            runners.append(runner)
            try:
                servers.append(UdpCrtpServer(sim, args.port + index, on_client=runner.start).start())
            except OSError as exc:
                raise UserFacingError(f"{exc} (is another simulator already serving it?)") from exc
            if args.realtime:
                runner.start()
        for server in servers:
            print(f"serving simulated Crazyflie at {server.uri}", flush=True)
        print("press Ctrl-C to stop", flush=True)
        if log is None:
            while not stop.wait(0.5):
                pass
        else:
            while not stop.wait(STATE_LOG_PERIOD_S):
                for server, sim in zip(servers, sims, strict=True):
                    log.write(json.dumps(_state_line(server.uri, sim)) + "\n")
                log.flush()
    finally:
        if log is not None:
            log.close()
        for server in servers:
            server.stop()
        for runner in runners:
            runner.stop()
        for deck in decks:
            deck.close()
    return 0


def _state_line(uri: str, sim) -> dict:
    with sim.lock:  # one instant: the time and the state of the same tick
        t_s, truth = sim.time_s, sim.true_state()
        motors = [sim.motor_ratio(k) for k in range(4)]
    return {
        "uri": uri,
        "t_s": round(t_s, 3),
        "z_m": round(truth.position[2], 4),
        "vz_mps": round(truth.velocity[2], 4),
        "on_ground": bool(truth.on_ground),
        "motors_on": any(ratio > 0 for ratio in motors),  # the firmware's motor commands
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="groundstation")
    register(parser.add_subparsers())
    args = parser.parse_args(argv)
    try:
        return run_serve(args)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover - `python -m crazyflie_sim.commands sim serve`
    sys.exit(main())
