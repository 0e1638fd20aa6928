"""``groundstation sim serve``: argument checks and two simulated Crazyflies that cflib scans and uses."""

from __future__ import annotations

import argparse
import socket
import threading

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from sim_link_stand_in import wait_for

from crazyflie_sim import commands as sim_cmds
from crazyflie_sim.crtp.udp_server import BASE_PORT
from neurocf_common.errors import UserFacingError


def parse(argv):
    parser = argparse.ArgumentParser()
    sim_cmds.register(parser.add_subparsers())
    return parser.parse_args(argv)


def two_free_scan_ports() -> int:
    for port in range(BASE_PORT, BASE_PORT + 9):
        sockets = []
        try:
            for candidate in (port, port + 1):
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                sockets.append(sock)
                sock.bind(("127.0.0.1", candidate))
            return port
        except OSError:
            continue
        finally:
            for sock in sockets:
                sock.close()
    pytest.skip("no two consecutive free cflib scan ports")


def test_serve_rejects_bad_arguments():
    with pytest.raises(UserFacingError, match="--count must be between 1 and 10"):
        sim_cmds.run_serve(parse(["sim", "serve", "--count", "11"]))
    with pytest.raises(UserFacingError, match="--port 80"):
        sim_cmds.run_serve(parse(["sim", "serve", "--port", "80"]))


def test_serve_refuses_a_state_log_it_cannot_write_before_serving(tmp_path):
    missing = tmp_path / "no-such-folder" / "state.jsonl"
    with pytest.raises(UserFacingError, match="--state-log .*No such file"):
        sim_cmds.run_serve(parse(["sim", "serve", "--state-log", str(missing)]))


def test_serve_two_crazyflies_that_cflib_scans_and_connects_to(capsys):
    port = two_free_scan_ports()
    args = parse(["sim", "serve", "--port", str(port), "--count", "2", "--seed", "5"])
    stop = threading.Event()
    server = threading.Thread(target=sim_cmds.run_serve, args=(args, stop), daemon=True)
    server.start()
    try:
        uris = [f"udp://127.0.0.1:{port}", f"udp://127.0.0.1:{port + 1}"]
        if not cflib.crtp.CLASSES:
            cflib.crtp.init_drivers()
        assert wait_for(lambda: all(u in [f for f, _ in cflib.crtp.scan_interfaces()] for u in uris), 5.0)
        with SyncCrazyflie(uris[1], cf=Crazyflie()) as scf:
            scf.wait_for_params()
            assert scf.cf.param.get_value("stabilizer.controller") is not None
    finally:
        stop.set()
        server.join(timeout=5.0)
    assert not server.is_alive()
    out = capsys.readouterr().out
    assert f"serving simulated Crazyflie at {uris[0]}" in out and uris[1] in out
