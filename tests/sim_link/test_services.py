"""Byte-level checks of each port against the firmware's layouts (no cflib, no threads)."""

from __future__ import annotations

import errno
import random
import struct

import pytest
from sim_link_stand_in import StandInCrazyflie

from crazyflie_sim.crtp.log_service import convert_value
from crazyflie_sim.crtp.packets import Packet, Port
from crazyflie_sim.crtp.responder import CrtpResponder
from crazyflie_sim.crtp.toc_tables import build_toc, log_type_byte, param_type_byte
from crazyflie_sim.firmware.variables import VariableTable


@pytest.fixture
def responder():
    return CrtpResponder(StandInCrazyflie())


def ask(responder, port, channel, data):
    return responder.handle(Packet(port, channel, bytes(data)))


def test_toc_crc_follows_names_types_and_order():
    def table(name="roll", ctype="float", swap=False):
        t = VariableTable()
        names = [(name, ctype), ("pitch", "float")]
        for n, c in reversed(names) if swap else names:
            t.add_log("stabilizer", n, c, lambda: 0)
        return t.log_variables()

    base = build_toc(table(), log_type_byte).crc
    assert base == build_toc(table(), log_type_byte).crc
    assert (
        len(
            {
                base,
                build_toc(table(name="rol"), log_type_byte).crc,
                build_toc(table(ctype="int16_t"), log_type_byte).crc,
                build_toc(table(swap=True), log_type_byte).crc,
            }
        )
        == 4
    )


def test_toc_rejects_names_the_firmware_cannot_send():
    t = VariableTable()
    t.add_log("averyveryverylonggroup", "andalongname", "float", lambda: 0)
    with pytest.raises(ValueError, match="longer than the firmware allows"):
        build_toc(t.log_variables(), log_type_byte)


def test_param_type_bytes_mark_read_only_and_persistent(responder):
    types = {e.variable.full_name: e.type_byte for e in responder.param.toc.entries}
    assert types["pid_rate.roll_kp"] == 0x06
    assert types["test.count"] == 0x08
    assert types["test.ro"] == 0x02 | 0x40
    assert types["test.nvm"] == 0x06 | 0x10
    assert param_type_byte is not None


def test_log_toc_info_and_items(responder):
    (info,) = ask(responder, Port.LOG, 0, [3])
    count, crc, blocks, ops = struct.unpack("<HIBB", info.data[1:])
    assert (info.data[0], count, blocks, ops) == (3, 7, 16, 128)
    assert crc == responder.log.toc.crc
    (item,) = ask(responder, Port.LOG, 0, [2, 2, 0])
    assert item.data == bytes([2, 2, 0, 7]) + b"gyro\0x\0"
    (past_end,) = ask(responder, Port.LOG, 0, [2, 99, 0])
    assert past_end.data == b"\x02"
    assert ask(responder, Port.LOG, 0, [1]) == []  # v1 TOC: the firmware no longer answers


def create(responder, block_id, settings, command=6):
    data = [command, block_id]
    for fetch, var_id in settings:
        data += list(struct.pack("<BH", fetch, var_id))
    (reply,) = ask(responder, Port.LOG, 1, data)
    assert reply.data[:2] == bytes([command, block_id])
    return reply.data[2]


def test_log_block_errors(responder):
    assert create(responder, 1, [(7, 0)]) == 0
    assert create(responder, 1, [(7, 0)]) == errno.EEXIST
    assert create(responder, 2, [(7, 77)]) == errno.ENOENT
    assert create(responder, 3, [(7, 0)] * 7) == errno.E2BIG  # 7 floats = 28 bytes > 26
    assert len(responder.log.blocks[3].ops) == 6  # the six that fitted stay, as in the firmware
    assert create(responder, 4, [(7, 0xFFFF)]) == errno.ENOENT  # raw memory: nothing to read
    assert create(responder, 9, [(7, 0)], command=0) == errno.ENOEXEC  # v1 create is gone
    assert create(responder, 9, [(7, 0)], command=7) == errno.ENOENT  # append to a missing block
    for block_id in range(10, 30):
        create(responder, block_id, [(1, 1)])
    assert len(responder.log.blocks) == 16
    assert create(responder, 40, [(1, 1)]) == errno.ENOMEM
    (reply,) = ask(responder, Port.LOG, 1, [3, 55, 10])
    assert reply.data == bytes([3, 55, errno.ENOENT])
    (reply,) = ask(responder, Port.LOG, 1, [5])
    assert reply.data[0] == 5 and reply.data[2] == 0 and responder.log.blocks == {}


def test_log_data_packets_on_the_period_with_timestamps(responder):
    # thrust (uint16) fetched as uint16, gyro.y (float) as int16, gyro.z (int16) as float.
    assert create(responder, 5, [(2, 1), (5, 3), (7, 4)]) == 0
    (reply,) = ask(responder, Port.LOG, 1, [3, 5, 1])  # period 1 x 10 ms
    assert reply.data == bytes([3, 5, 0])
    start = responder.log.blocks[5].next_due_ms - 10
    packets = responder.log.due_packets(start + 35)
    assert [p.data[0] for p in packets] == [5, 5, 5]
    stamps = [int.from_bytes(p.data[1:4], "little") for p in packets]
    assert [s - start for s in stamps] == [10, 20, 30]
    assert packets[0].data[4:] == struct.pack("<Hhf", 40000, -2, -12.0)
    assert responder.log.due_packets(start + 35) == []
    ask(responder, Port.LOG, 1, [4, 5])
    assert responder.log.due_packets(start + 100) == []


def test_log_start_v2_takes_milliseconds(responder):
    create(responder, 6, [(7, 0)])
    ask(responder, Port.LOG, 1, [8, 6, *struct.pack("<H", 2)])
    assert responder.log.blocks[6].period_ms == 2


@pytest.mark.parametrize(
    ("value", "ctype", "fetch", "expected"),
    [
        (-2.7, "float", 5, struct.pack("<h", -2)),
        (70000, "uint32_t", 2, struct.pack("<H", 70000 & 0xFFFF)),
        (3, "uint8_t", 7, struct.pack("<f", 3.0)),
        (1.5, "float", 8, struct.pack("<e", 1.5)),
    ],
)
def test_log_value_conversion_as_log_run_block(value, ctype, fetch, expected):
    assert convert_value(value, ctype, fetch) == expected


def test_param_read_write_echo_and_read_only(responder):
    (reply,) = ask(responder, Port.PARAM, 1, [0, 0])
    assert reply.data == bytes([0, 0, 0]) + struct.pack("<f", 250.0)
    write = bytes([0, 0]) + struct.pack("<f", 99.5)
    (echo,) = ask(responder, Port.PARAM, 2, write)
    assert echo.channel == 2 and echo.data == write
    assert responder.sim.values["kp"] == 99.5
    assert ask(responder, Port.PARAM, 2, bytes([2, 0]) + struct.pack("<i", 5)) == []  # read-only: silent
    (missing,) = ask(responder, Port.PARAM, 2, bytes([50, 0, 1]))
    assert missing.data == bytes([50, 0, 2])
    (missing,) = ask(responder, Port.PARAM, 1, [50, 0])
    assert missing.data == bytes([50, 0, errno.ENOENT])


def test_param_set_by_name(responder):
    def set_by_name(name, type_byte, value):
        group, var = name.split(".")
        (reply,) = ask(
            responder,
            Port.PARAM,
            3,
            b"\0" + group.encode() + b"\0" + var.encode() + b"\0" + bytes([type_byte]) + value,
        )
        return reply.data

    assert set_by_name("test.count", 0x08, b"\x2a") == b"\0test\0count\0\0"
    assert responder.sim.values["count"] == 42
    assert set_by_name("test.count", 0x06, b"\0\0\0\0")[-1] == errno.EINVAL
    assert set_by_name("test.ro", 0x02, b"\0\0\0\0")[-1] == errno.EACCES
    assert set_by_name("test.nope", 0x08, b"\0")[-1] == errno.ENOENT


def test_param_persistent_store_state_clear_and_defaults(responder):
    nvm = bytes([4, 0])  # test.nvm is TOC id 4
    (ext,) = ask(responder, Port.PARAM, 3, b"\x07" + nvm)
    assert ext.data == b"\x07" + nvm + b"\x00\x01"
    (ext,) = ask(responder, Port.PARAM, 3, b"\x07\x00\x00")
    assert ext.data == b"\x07\x00\x00" + bytes([errno.ENOENT])
    (state,) = ask(responder, Port.PARAM, 3, b"\x04" + nvm)
    assert state.data == b"\x04" + nvm + b"\x00" + struct.pack("<f", 1.5)
    responder.sim.values["nvm"] = 2.25
    (stored,) = ask(responder, Port.PARAM, 3, b"\x03" + nvm)
    assert stored.data[3] == 0
    (state,) = ask(responder, Port.PARAM, 3, b"\x04" + nvm)
    assert state.data == b"\x04" + nvm + b"\x01" + struct.pack("<ff", 1.5, 2.25)
    (default,) = ask(responder, Port.PARAM, 3, b"\x08" + nvm)
    assert default.data == b"\x08" + nvm + b"\x00" + struct.pack("<f", 1.5)
    (cleared,) = ask(responder, Port.PARAM, 3, b"\x05" + nvm)
    assert cleared.data[3] == 0
    (cleared,) = ask(responder, Port.PARAM, 3, b"\x05" + nvm)
    assert cleared.data[3] == errno.ENOENT
    (not_persistent,) = ask(responder, Port.PARAM, 3, b"\x03\x00\x00")
    assert not_persistent.data[3] == errno.ENOENT
    (no_default,) = ask(responder, Port.PARAM, 3, b"\x08\x02\x00")  # read-only test.ro
    assert no_default.data == b"\x08\x02\x00" + bytes([errno.ENOENT])


def test_link_platform_and_memory_answers(responder):
    (source,) = ask(responder, Port.LINK, 1, [0])
    assert source.data == b"Bitcraze Crazyflie".ljust(30, b"\0")
    ping = bytes([0xAA]) + struct.pack("<d", 1.0)
    assert ask(responder, Port.LINK, 0, ping)[0].data == ping
    (version,) = ask(responder, Port.PLATFORM, 1, [0])
    assert version.data == bytes([0, 12, 0, 0, 0])
    assert ask(responder, Port.PLATFORM, 1, [1])[0].data == b"\x012026.08"
    assert ask(responder, Port.MEM, 0, [1])[0].data == bytes([1, 0])
    assert responder.handle(Packet(Port.LINK, 3, b"")) == []  # a null packet reaches no port


def test_arming_and_supervisor(responder):
    (reply,) = ask(responder, Port.SUPERVISOR, 1, [1, 1])
    assert reply.data == bytes([0x81, 1, 1]) and responder.sim.armed
    (bits,) = ask(responder, Port.SUPERVISOR, 0, [0x0C])
    assert bits.data == bytes([0x8C]) + struct.pack("<H", 0b1011)
    (armed,) = ask(responder, Port.SUPERVISOR, 0, [2])
    assert armed.data == bytes([0x82, 1])
    (legacy,) = ask(responder, Port.PLATFORM, 0, [1, 0])
    assert legacy.data == bytes([1, 1, 0]) and not responder.sim.armed
    ask(responder, Port.SUPERVISOR, 1, [3])
    assert responder.sim.calls_named("emergency_stop")


def test_setpoint_decoding(responder):
    sim = responder.sim
    ask(responder, Port.SETPOINT, 0, struct.pack("<fffH", 1.0, -2.0, 30.0, 40000))
    ask(responder, Port.SETPOINT_GENERIC, 0, struct.pack("<Bffff", 8, 0.1, 0.2, 0.3, 10.0))
    ask(responder, Port.SETPOINT_GENERIC, 0, struct.pack("<Bffff", 10, 0.5, 0.0, 5.0, 0.4))
    ask(responder, Port.SETPOINT_GENERIC, 0, struct.pack("<Bffff", 7, 1.0, 2.0, 0.5, 90.0))
    ask(responder, Port.SETPOINT_GENERIC, 0, b"\x00")
    ask(responder, Port.SETPOINT_GENERIC, 1, struct.pack("<BI", 0, 150))
    ask(responder, Port.SETPOINT_GENERIC, 0, struct.pack("<Bff", 8, 0.1, 0.2))  # wrong length: ignored
    assert sim.calls_named("setpoint_rpyt") == [("setpoint_rpyt", 1.0, -2.0, 30.0, 40000)]
    assert sim.calls_named("setpoint_velocity_world")[0][1:3] == pytest.approx((0.1, 0.2))
    assert sim.calls_named("setpoint_hover")[0][4] == pytest.approx(0.4)
    assert sim.calls_named("setpoint_position") == [("setpoint_position", 1.0, 2.0, 0.5, 90.0)]
    assert sim.calls_named("setpoint_stop") and sim.calls_named("notify_setpoint_stop")[0][1] == 150
    assert len(sim.calls_named("setpoint_velocity_world")) == 1 and responder.commander.ignored == 1


def test_high_level_commands_group_mask_and_replies(responder):
    sim = responder.sim
    (reply,) = ask(responder, Port.SETPOINT_HL, 0, struct.pack("<BBff?f", 7, 0, 1.0, 0.0, True, 2.0))
    assert reply.data == bytes([7, 0, 0, 0])
    assert sim.calls_named("hl_takeoff") == [("hl_takeoff", 1.0, 2.0, None)]
    ask(responder, Port.SETPOINT_HL, 0, struct.pack("<BBff?f", 8, 2, 0.0, 0.5, False, 3.0))
    assert sim.calls_named("hl_land") == []  # group 2 while this Crazyflie is in no group
    ask(responder, Port.SETPOINT_HL, 0, bytes([0, 0b11]))
    ask(responder, Port.SETPOINT_HL, 0, struct.pack("<BBff?f", 8, 2, 0.0, 0.5, False, 3.0))
    assert sim.calls_named("hl_land") == [("hl_land", 0.0, 3.0, 0.5)]
    ask(responder, Port.SETPOINT_HL, 0, struct.pack("<BBBBfffff", 12, 0, 1, 0, 0.5, 0.0, 0.0, 0.0, 2.0))
    assert sim.calls_named("hl_go_to") == [("hl_go_to", 0.5, 0.0, 0.0, 0.0, 2.0, True)]
    (unsupported,) = ask(responder, Port.SETPOINT_HL, 0, bytes([5, 0, 0, 0, 0, 0, 0, 0, 0, 0]))
    assert unsupported.data[3] == errno.ENOEXEC


def test_localization(responder):
    sim = responder.sim
    ask(responder, Port.LOCALIZATION, 0, struct.pack("<fff", 1.0, 2.0, 3.0))
    ask(responder, Port.LOCALIZATION, 1, struct.pack("<Bfffffff", 8, 1, 2, 3, 0, 0, 0, 1))
    ask(responder, Port.LOCALIZATION, 2, struct.pack("<BhhhBhhh", 1, 5, 5, 5, 0xE7, 100, -200, 300))
    ask(responder, Port.LOCALIZATION, 1, bytes([3]))
    assert sim.calls_named("extpos") == [("extpos", 1.0, 2.0, 3.0), ("extpos", 0.1, -0.2, 0.3)]
    assert sim.calls_named("extpose") == [("extpose", 1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0)]
    assert sim.calls_named("emergency_stop")


def test_console_and_app_channel(responder):
    packets = responder.poll()
    text = b"".join(p.data for p in packets if p.port == Port.CONSOLE).decode()
    assert text == "SYS: Crazyflie simulator stand-in\n"
    assert all(len(p.data) <= 30 for p in packets)
    ask(responder, Port.PLATFORM, 2, b"abc")
    (app,) = [p for p in responder.poll() if p.port == Port.PLATFORM]
    assert (app.channel, app.data) == (2, b"cba")
    responder.sim.appchannel_sink(bytes(40))
    (long_app,) = responder.poll()
    assert len(long_app.data) == 30 and responder.app_truncated == 1


def test_random_packets_never_raise(responder):
    rng = random.Random(7)
    for _ in range(5000):
        port = rng.choice([0, 2, 3, 4, 5, 6, 7, 8, 9, 13, 15])
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(31)))
        for reply in responder.handle(Packet(port, rng.randrange(4), data)):
            assert len(reply.data) <= 30
    responder.poll()
