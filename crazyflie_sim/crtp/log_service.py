"""The log port (5), as log.c in crazyflie-firmware 2026.08 serves it.

Channels: 0 TOC, 1 control, 2 data.

TOC (channel 0): ``CMD_GET_INFO_V2`` (3) -> ``[3, le16 count, le32 crc, 16 max blocks, 128 max ops]``;
``CMD_GET_ITEM_V2`` (2, le16 id) -> ``[2, le16 id, type, group NUL name NUL]`` or ``[2]`` past the end.
The v1 TOC commands (0, 1) get no answer: the firmware dropped them.

Control (channel 1): every command is answered with the first two request bytes and an errno,
``[cmd, block id, errno]`` (3 bytes). Create v2 (6) / append v2 (7): ``[cmd, id, (fetch type, le16 var
id)*]``; start (3): ``[3, id, period / 10 ms]``; start v2 (8): ``[8, id, le16 period ms]``; stop (4);
delete (2); reset (5). Errors: EEXIST (create on a used id), ENOMEM (17th block or 129th variable),
ENOENT (unknown block or variable id; raw-memory variables too, the simulator has no RAM to read),
E2BIG (a block's values would pass 26 bytes; the variables appended before it stay), ENOEXEC (v1 create
and append, unknown commands).

Data (channel 2), at each period of a started block: ``[id, le24 timestamp ms, values...]``. Each
value is read as its stored C type and converted to the requested fetch type as logRunBlock does:
``int <- float`` truncates toward zero, integers keep their low bytes, ``float <- int`` is exact, FP16 is
IEEE half. The timestamp is the simulator clock at the period boundary (the firmware's timer tick), so
consecutive packets of a 10 ms block step by exactly 10 ms.
"""

from __future__ import annotations

import errno
import struct
from dataclasses import dataclass, field

from crazyflie_sim.crtp.packets import Packet, Port
from crazyflie_sim.crtp.toc_tables import (
    LOG_TYPE_SIZE,
    Toc,
    TocEntry,
    build_toc,
    item_payload,
    log_type_byte,
)
from crazyflie_sim.firmware.variables import VariableTable

TOC_CH, CONTROL_CH, DATA_CH = 0, 1, 2
CMD_GET_ITEM_V2, CMD_GET_INFO_V2 = 2, 3
CREATE_V1, APPEND_V1, DELETE, START, STOP, RESET, CREATE_V2, APPEND_V2, START_V2 = range(9)
MAX_BLOCKS, MAX_OPS, MAX_LEN = 16, 128, 26
RAW_MEMORY_ID = 0xFFFF
MAX_CATCH_UP_MS = 1000  # after a longer stall the block resynchronises instead of bursting


@dataclass
class LogOp:
    entry: TocEntry
    fetch_type: int


@dataclass
class LogBlock:
    block_id: int
    ops: list[LogOp] = field(default_factory=list)
    period_ms: int = 0
    running: bool = False
    next_due_ms: int = 0
    skipped: int = 0

    def payload_length(self) -> int:
        return sum(LOG_TYPE_SIZE[op.fetch_type] for op in self.ops)


def convert_value(value: float | int, stored_ctype: str, fetch_type: int) -> bytes:
    """One value in its fetch type's wire form, converted as the firmware's logRunBlock converts it."""
    if stored_ctype == "float":
        as_float = float(value)
        as_int = int(max(min(as_float, 2**31 - 1), -(2**31))) if as_float == as_float else 0
    else:
        as_int = int(value)
        as_float = float(as_int)
    if fetch_type == 7:
        return struct.pack("<f", as_float)
    if fetch_type == 8:
        return struct.pack("<e", max(min(as_float, 65504.0), -65504.0))
    size = LOG_TYPE_SIZE[fetch_type]
    return (as_int & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


class LogService:
    """Log blocks of one simulated Crazyflie; time is passed in (simulator milliseconds)."""

    def __init__(self, variables: VariableTable) -> None:
        self._variables = variables
        self._toc: Toc | None = None
        self.blocks: dict[int, LogBlock] = {}

    @property
    def toc(self) -> Toc:
        # Rebuilt when the table grows, so the CRC follows the TOC.
        current = self._variables.log_variables()
        if self._toc is None or len(self._toc) != len(current):
            self._toc = build_toc(current, log_type_byte)
        return self._toc

    def handle(self, packet: Packet, now_ms: int) -> list[Packet]:
        if packet.channel == TOC_CH and packet.data:
            return self._handle_toc(packet.data)
        if packet.channel == CONTROL_CH and packet.data:
            return [self._handle_control(packet.data, now_ms)]
        return []

    def _handle_toc(self, data: bytes) -> list[Packet]:
        toc = self.toc
        if data[0] == CMD_GET_INFO_V2:
            return [
                Packet(Port.LOG, TOC_CH, struct.pack("<BHIBB", CMD_GET_INFO_V2, len(toc), toc.crc, 16, 128))
            ]
        if data[0] == CMD_GET_ITEM_V2 and len(data) >= 3:
            entry = toc.get(struct.unpack_from("<H", data, 1)[0])
            if entry is None:
                return [Packet(Port.LOG, TOC_CH, bytes((CMD_GET_ITEM_V2,)))]
            return [Packet(Port.LOG, TOC_CH, item_payload(CMD_GET_ITEM_V2, entry))]
        return []

    def _handle_control(self, data: bytes, now_ms: int) -> Packet:
        command = data[0]
        block_id = data[1] if len(data) > 1 else 0
        if command in (CREATE_V2, APPEND_V2):
            settings = [struct.unpack_from("<BH", data, 2 + 3 * i) for i in range((len(data) - 2) // 3)]
            ret = (
                self._create(block_id, settings) if command == CREATE_V2 else self._append(block_id, settings)
            )
        elif command == START and len(data) >= 3:
            ret = self._start(block_id, data[2] * 10, now_ms)
        elif command == START_V2 and len(data) >= 4:
            ret = self._start(block_id, struct.unpack_from("<H", data, 2)[0], now_ms)
        elif command == STOP:
            ret = self._stop(block_id)
        elif command == DELETE:
            ret = self._delete(block_id)
        elif command == RESET:
            self.reset()
            ret = 0
        else:
            ret = errno.ENOEXEC
        return Packet(Port.LOG, CONTROL_CH, bytes((command, block_id, ret)))

    def _ops_in_use(self) -> int:
        return sum(len(block.ops) for block in self.blocks.values())

    def _create(self, block_id: int, settings: list[tuple[int, int]]) -> int:
        if block_id in self.blocks:
            return errno.EEXIST
        if len(self.blocks) >= MAX_BLOCKS:
            return errno.ENOMEM
        self.blocks[block_id] = LogBlock(block_id)
        return self._append(block_id, settings)

    def _append(self, block_id: int, settings: list[tuple[int, int]]) -> int:
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        toc = self.toc
        for type_byte, var_id in settings:
            fetch_type = type_byte & 0x0F
            if fetch_type not in LOG_TYPE_SIZE:
                return errno.EINVAL
            if block.payload_length() + LOG_TYPE_SIZE[fetch_type] > MAX_LEN:
                return errno.E2BIG
            if self._ops_in_use() >= MAX_OPS:
                return errno.ENOMEM
            entry = toc.get(var_id) if var_id != RAW_MEMORY_ID else None
            if entry is None:
                return errno.ENOENT
            block.ops.append(LogOp(entry, fetch_type))
        return 0

    def _start(self, block_id: int, period_ms: int, now_ms: int) -> int:
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        block.period_ms = period_ms
        block.running = True
        # A zero period is the firmware's single shot: run once, now.
        block.next_due_ms = now_ms + period_ms
        return 0

    def _stop(self, block_id: int) -> int:
        block = self.blocks.get(block_id)
        if block is None:
            return errno.ENOENT
        block.running = False
        return 0

    def _delete(self, block_id: int) -> int:
        return 0 if self.blocks.pop(block_id, None) is not None else errno.ENOENT

    def reset(self) -> None:
        self.blocks.clear()

    def next_due_ms(self) -> int | None:
        due = [block.next_due_ms for block in self.blocks.values() if block.running]
        return min(due) if due else None

    def due_packets(self, now_ms: int) -> list[Packet]:
        """Data packets of every block whose period boundary has passed, oldest first."""
        out: list[tuple[int, Packet]] = []
        for block in self.blocks.values():
            if not block.running:
                continue
            if block.period_ms > 0 and now_ms - block.next_due_ms > MAX_CATCH_UP_MS:
                missed = (now_ms - block.next_due_ms) // block.period_ms
                block.skipped += missed
                block.next_due_ms += missed * block.period_ms
            while block.next_due_ms <= now_ms:
                out.append((block.next_due_ms, self._data_packet(block, block.next_due_ms)))
                if block.period_ms == 0:
                    block.running = False
                    break
                block.next_due_ms += block.period_ms
        out.sort(key=lambda item: item[0])
        return [packet for _, packet in out]

    def _data_packet(self, block: LogBlock, timestamp_ms: int) -> Packet:
        payload = bytearray((block.block_id,))
        payload += (timestamp_ms & 0xFFFFFF).to_bytes(3, "little")
        for op in block.ops:
            var = op.entry.variable
            payload += convert_value(var.get(), var.ctype, op.fetch_type)
        return Packet(Port.LOG, DATA_CH, bytes(payload))
