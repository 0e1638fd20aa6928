"""The weight blob, format version 1 (``docs/weights-format.md``): ``write_blob`` and ``read_blob``.

Layout: a 64-byte header, then ``n_param_sets`` parameter sets of three pathways (P, I, D), each
``f64 input_scale, f32 tau, f32 gain, f32 out_scale, u32 0`` and nine f32[N] arrays in the order of
``params.ARRAY_FIELDS``; a trailing CRC32 (``zlib.crc32``) of everything before it. Little-endian.

The reader applies every validation rule of the format, in the same order and with the same status
codes as the deck (``deck_firmware/core/blob.h``), so both sides reject a blob for the same reason.
``write_blob(read_blob(b)) == b`` for every valid blob.
"""

from __future__ import annotations

import struct
import zlib
from enum import IntEnum

import numpy as np

from neurocf_common.errors import UserFacingError
from training.snn.params import ARRAY_FIELDS, InputKind, NetworkParams, ParamSet, PathwayParams, RngKind

MAGIC = b"SNNW"
FORMAT_VERSION = 1
HEADER_SIZE = 64
MIN_SIZE = HEADER_SIZE + 4
PATHWAY_FIXED = 24
PER_UNIT = 4 * len(ARRAY_FIELDS)
_HEADER = struct.Struct("<4sHHIBBBB3B3B3HIB3x16s12x")
_PATHWAY_HEAD = struct.Struct("<dfffI")
assert _HEADER.size == HEADER_SIZE and _PATHWAY_HEAD.size == PATHWAY_FIXED


class BlobStatus(IntEnum):
    """Why a blob was rejected; the values are those of the deck's ``BlobStatus`` and its USB protocol."""

    OK = 0
    TOO_SHORT = 1
    BAD_MAGIC = 2
    BAD_VERSION = 3
    BAD_HEADER_SIZE = 4
    SIZE_MISMATCH = 5
    BAD_CRC = 6
    LAYOUT_MISMATCH = 7
    BAD_RNG_KIND = 8
    BAD_AXIS_MASK = 9
    BAD_PARAM_SET_COUNT = 10
    BAD_AXIS_PARAM_SET = 11
    BAD_INPUT_KIND = 12
    BAD_UNITS = 13
    RESERVED_NON_ZERO = 14
    NOT_FINITE = 15
    BAD_DECAY = 16
    BAD_COUNTER_BOUND = 17
    WRONG_SHAPE = 18
    BAD_IWTA_MASK = 19


class BlobError(UserFacingError):
    """A weight blob that is not valid; ``code`` is its ``BlobStatus``."""

    def __init__(self, code: BlobStatus, source: str, detail: str) -> None:
        super().__init__(f"{source}: not a valid weight blob: {detail}")
        self.code = code


def pathway_size(n_units: int) -> int:
    return PATHWAY_FIXED + PER_UNIT * n_units


def blob_size(n_units: tuple[int, int, int], n_param_sets: int) -> int:
    return HEADER_SIZE + n_param_sets * sum(pathway_size(n) for n in n_units) + 4


# ------------------------------------------------------------------------------------------------ writing


def _pathway_bytes(pw: PathwayParams) -> bytes:
    head = _PATHWAY_HEAD.pack(pw.input_scale, pw.tau, pw.gain, pw.out_scale, 0)
    return head + b"".join(getattr(pw, name).astype("<f4").tobytes() for name in ARRAY_FIELDS)


def write_blob(params: NetworkParams) -> bytes:
    """The blob of ``params`` (CRC included)."""
    n_units = params.n_units
    total = blob_size(n_units, len(params.param_sets))
    header = _HEADER.pack(
        MAGIC,
        FORMAT_VERSION,
        HEADER_SIZE,
        total,
        int(params.rng_kind),
        params.axis_mask,
        len(params.param_sets),
        params.iwta_mask,
        *params.axis_param_set,
        *(int(k) for k in params.input_kind),
        *n_units,
        params.rng_seed & 0xFFFFFFFF,
        params.param_decimals,
        bytes(params.model_id),
    )
    body = b"".join(_pathway_bytes(ps.pathway(t)) for ps in params.param_sets for t in ("p", "i", "d"))
    data = header + body
    assert len(data) + 4 == total
    return data + struct.pack("<I", zlib.crc32(data))


# ------------------------------------------------------------------------------------------------ reading


def _check_pathway(data: bytes, offset: int, n: int, where: str, fail) -> None:
    scale, tau, gain, out_scale, reserved = _PATHWAY_HEAD.unpack_from(data, offset)
    if reserved:
        fail(BlobStatus.RESERVED_NON_ZERO, f"{where}: the reserved word is {reserved:#x}, must be 0")
    for name, value in (("input_scale", scale), ("tau", tau), ("gain", gain), ("out_scale", out_scale)):
        if not np.isfinite(value):
            fail(BlobStatus.NOT_FINITE, f"{where}: {name} is {value}")
    arrays = np.frombuffer(data, dtype="<f4", count=len(ARRAY_FIELDS) * n, offset=offset + PATHWAY_FIXED)
    arrays = arrays.reshape(len(ARRAY_FIELDS), n)
    bad = np.argwhere(~np.isfinite(arrays))
    if len(bad):
        row, unit = bad[0]
        fail(BlobStatus.NOT_FINITE, f"{where}: {ARRAY_FIELDS[row]}[{unit}] is {arrays[row, unit]}")
    for name in ("decay_i", "decay_v"):
        values = arrays[ARRAY_FIELDS.index(name)]
        outside = np.flatnonzero(~((values >= 0) & (values <= 1)))
        if len(outside):
            fail(
                BlobStatus.BAD_DECAY,
                f"{where}: {name}[{outside[0]}] = {values[outside[0]]} is outside [0, 1]",
            )
    bounds = arrays[ARRAY_FIELDS.index("counter_bound")]
    negative = np.flatnonzero(~(bounds >= 0))
    if len(negative):
        fail(
            BlobStatus.BAD_COUNTER_BOUND, f"{where}: counter_bound[{negative[0]}] = {bounds[negative[0]]} < 0"
        )


def _decode_pathway(data: bytes, offset: int, n: int) -> PathwayParams:
    scale, tau, gain, out_scale, _ = _PATHWAY_HEAD.unpack_from(data, offset)
    arrays = np.frombuffer(data, dtype="<f4", count=len(ARRAY_FIELDS) * n, offset=offset + PATHWAY_FIXED)
    arrays = arrays.astype(np.float32).reshape(len(ARRAY_FIELDS), n)
    return PathwayParams(
        input_scale=scale,
        tau=np.float32(tau),
        gain=np.float32(gain),
        out_scale=np.float32(out_scale),
        **{name: arrays[k] for k, name in enumerate(ARRAY_FIELDS)},
    )


def validate_blob(data: bytes, source: str = "<blob>") -> None:
    """Every rule of ``docs/weights-format.md``; raises ``BlobError`` naming the first one broken."""

    def fail(code: BlobStatus, detail: str):
        raise BlobError(code, source, detail)

    size = len(data)
    if size < MIN_SIZE:
        fail(BlobStatus.TOO_SHORT, f"{size} bytes, the smallest possible blob is {MIN_SIZE}")
    if data[:4] != MAGIC:
        fail(BlobStatus.BAD_MAGIC, f"starts with {bytes(data[:4])!r}, expected {MAGIC!r}")
    fields = _HEADER.unpack_from(data, 0)
    version, header_size, total = fields[1], fields[2], fields[3]
    if version != FORMAT_VERSION:
        fail(BlobStatus.BAD_VERSION, f"format version {version}; this reader knows version {FORMAT_VERSION}")
    if header_size != HEADER_SIZE:
        fail(BlobStatus.BAD_HEADER_SIZE, f"header_size is {header_size}, expected {HEADER_SIZE}")
    if total != size:
        fail(BlobStatus.SIZE_MISMATCH, f"the header says {total} bytes but there are {size} (truncated?)")
    (stored_crc,) = struct.unpack_from("<I", data, size - 4)
    actual_crc = zlib.crc32(bytes(data[: size - 4]))
    if stored_crc != actual_crc:
        fail(BlobStatus.BAD_CRC, f"CRC32 mismatch (stored {stored_crc:#010x}, computed {actual_crc:#010x})")
    rng_kind, axis_mask, n_sets, iwta_mask = fields[4:8]
    axis_sets, input_kinds, n_units = fields[8:11], fields[11:14], fields[14:17]
    implied = HEADER_SIZE + n_sets * (3 * PATHWAY_FIXED + PER_UNIT * sum(n_units)) + 4
    if implied != total:
        fail(
            BlobStatus.LAYOUT_MISMATCH,
            f"{n_sets} parameter sets of n_units {list(n_units)} need {implied} bytes, the blob has {total}",
        )
    if rng_kind not in tuple(int(kind) for kind in RngKind):
        fail(
            BlobStatus.BAD_RNG_KIND,
            f"rng_kind {rng_kind} is unknown (0 = mt19937, 1 = ctrhash32, 2 = ctrhash32s)",
        )
    if axis_mask == 0 or axis_mask > 7:
        fail(BlobStatus.BAD_AXIS_MASK, f"axis_mask {axis_mask:#x} (must be 1..7: bit 0 roll, 1 pitch, 2 yaw)")
    if n_sets == 0 or n_sets > 3:
        fail(BlobStatus.BAD_PARAM_SET_COUNT, f"n_param_sets is {n_sets}, must be 1..3")
    for axis, name in enumerate(("roll", "pitch", "yaw")):
        if axis_mask >> axis & 1 and axis_sets[axis] >= n_sets:
            fail(
                BlobStatus.BAD_AXIS_PARAM_SET,
                f"axis {name} uses parameter set {axis_sets[axis]} but there are only {n_sets}",
            )
    for term, kind in zip("PID", input_kinds, strict=True):
        if kind > int(InputKind.MEASUREMENT):
            fail(BlobStatus.BAD_INPUT_KIND, f"input_kind of {term} is {kind} (0 = error, 1 = measurement)")
    for term, n in zip("PID", n_units, strict=True):
        if n == 0 or n % 2:
            fail(BlobStatus.BAD_UNITS, f"n_units of {term} is {n}, must be even and at least 2")
    if iwta_mask > 7:
        fail(BlobStatus.BAD_IWTA_MASK, f"iwta_mask {iwta_mask:#x} (must be 0..7: bit 0 P, 1 I, 2 D)")
    if any(data[33:36]) or any(data[52:64]):
        fail(BlobStatus.RESERVED_NON_ZERO, "a reserved header byte (33..35 or 52..63) is not 0")
    offset = HEADER_SIZE
    for set_index in range(n_sets):
        for term, n in zip("PID", n_units, strict=True):
            _check_pathway(data, offset, n, f"parameter set {set_index} pathway {term}", fail)
            offset += pathway_size(n)


def read_blob(
    data: bytes, source: str = "<blob>", expect_units: tuple[int, int, int] | None = None
) -> NetworkParams:
    """Validate and decode a blob. ``expect_units`` adds the deck's "wrong shape" check."""
    data = bytes(data)
    validate_blob(data, source)
    fields = _HEADER.unpack_from(data, 0)
    n_sets = fields[6]
    n_units = tuple(fields[14:17])
    if expect_units is not None and tuple(expect_units) != n_units:
        raise BlobError(
            BlobStatus.WRONG_SHAPE, source, f"n_units {list(n_units)}, this target needs {list(expect_units)}"
        )
    offset = HEADER_SIZE
    sets = []
    for _ in range(n_sets):
        pathways = []
        for n in n_units:
            pathways.append(_decode_pathway(data, offset, n))
            offset += pathway_size(n)
        sets.append(ParamSet(*pathways))
    try:
        return NetworkParams(
            param_sets=tuple(sets),
            axis_param_set=tuple(fields[8:11]),
            axis_mask=fields[5],
            iwta_mask=fields[7],
            input_kind=tuple(InputKind(k) for k in fields[11:14]),
            rng_kind=RngKind(fields[4]),
            rng_seed=fields[17],
            param_decimals=fields[18],
            model_id=fields[19],
        )
    except ValueError as exc:  # every rule above should already have caught this; keep the message
        raise BlobError(BlobStatus.LAYOUT_MISMATCH, source, str(exc)) from None
