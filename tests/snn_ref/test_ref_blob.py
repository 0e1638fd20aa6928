"""The weight blob: round trip, sizes, the C header, and every validation rule of docs/weights-format.md."""

from __future__ import annotations

import shutil
import struct
import subprocess
import zlib

import numpy as np
import pytest

from neurocf_common.errors import UserFacingError
from training.snn.blob import BlobError, BlobStatus, blob_size, read_blob, write_blob
from training.snn.c_header import c_header

DEFAULT_UNITS = (80, 80, 160)


@pytest.fixture
def blob(make_params):
    return write_blob(make_params(seed=3, n_units=(4, 4, 8), n_sets=2))


def with_crc(data: bytes) -> bytes:
    """Recompute the trailing CRC so a test reaches the rule it means to break."""
    body = data[:-4]
    return body + struct.pack("<I", zlib.crc32(body))


def patched(data: bytes, offset: int, fmt: str, value) -> bytes:
    out = bytearray(data)
    struct.pack_into(fmt, out, offset, value)
    return with_crc(bytes(out))


def rejected(data: bytes, code: BlobStatus, words: str) -> None:
    with pytest.raises(BlobError) as info:
        read_blob(data, "weights.snnw")
    assert info.value.code == code, str(info.value)
    assert isinstance(info.value, UserFacingError)
    message = str(info.value)
    assert message.startswith("weights.snnw: ") and words in message, message


def test_round_trip_is_byte_identical(make_params):
    for params in (make_params(seed=1), make_params(seed=2, n_sets=1, axis_mask=0b011)):
        data = write_blob(params)
        again = read_blob(data)
        assert write_blob(again) == data
        assert again.axis_mask == params.axis_mask and again.rng_seed == params.rng_seed
        np.testing.assert_array_equal(
            again.param_sets[0].i.counter_bound, params.param_sets[0].i.counter_bound
        )
        assert again.param_sets[0].d.input_scale == params.param_sets[0].d.input_scale


def test_default_size_matches_the_format_page(make_params):
    assert blob_size(DEFAULT_UNITS, 3) == 34844
    assert len(write_blob(make_params(n_units=DEFAULT_UNITS))) == 34844


def test_tinysnn_blob_round_trips(tinysnn_params):
    data = write_blob(tinysnn_params)
    assert len(data) == blob_size(DEFAULT_UNITS, 1) == 11660
    assert write_blob(read_blob(data)) == data


def test_truncation_and_crc(blob):
    rejected(blob[:67], BlobStatus.TOO_SHORT, "67 bytes")
    rejected(blob[:-1], BlobStatus.SIZE_MISMATCH, "truncated")
    rejected(blob + b"\0", BlobStatus.SIZE_MISMATCH, "header says")
    flipped = bytearray(blob)
    flipped[200] ^= 0x01
    rejected(bytes(flipped), BlobStatus.BAD_CRC, "CRC32 mismatch")
    rejected(blob[:-4] + bytes(4), BlobStatus.BAD_CRC, "CRC32 mismatch")


def test_header_identity_rules(blob):
    rejected(with_crc(b"SNNX" + blob[4:]), BlobStatus.BAD_MAGIC, "expected b'SNNW'")
    rejected(patched(blob, 4, "<H", 2), BlobStatus.BAD_VERSION, "format version 2")
    rejected(patched(blob, 6, "<H", 60), BlobStatus.BAD_HEADER_SIZE, "header_size is 60")
    rejected(patched(blob, 8, "<I", len(blob) + 8), BlobStatus.SIZE_MISMATCH, "header says")


def test_layout_and_range_rules(blob):
    rejected(patched(blob, 22, "<H", 6), BlobStatus.LAYOUT_MISMATCH, "n_units [6, 4, 8]")
    rejected(patched(blob, 14, "B", 3), BlobStatus.LAYOUT_MISMATCH, "3 parameter sets")
    rejected(patched(blob, 12, "B", 3), BlobStatus.BAD_RNG_KIND, "rng_kind 3")
    rejected(patched(blob, 13, "B", 0), BlobStatus.BAD_AXIS_MASK, "axis_mask 0x0")
    rejected(patched(blob, 13, "B", 8), BlobStatus.BAD_AXIS_MASK, "axis_mask 0x8")
    rejected(patched(blob, 16 + 1, "B", 2), BlobStatus.BAD_AXIS_PARAM_SET, "axis pitch uses parameter set 2")
    rejected(patched(blob, 19 + 2, "B", 2), BlobStatus.BAD_INPUT_KIND, "input_kind of D is 2")
    odd = patched(patched(blob, 22, "<H", 3), 24, "<H", 5)  # same total, P odd
    rejected(odd, BlobStatus.BAD_UNITS, "n_units of P is 3")
    zero = patched(patched(blob, 22, "<H", 0), 24, "<H", 8)
    rejected(zero, BlobStatus.BAD_UNITS, "n_units of P is 0")
    rejected(patched(blob, 15, "B", 9), BlobStatus.BAD_IWTA_MASK, "iwta_mask 0x9")
    for offset in (33, 35, 52, 63):
        rejected(patched(blob, offset, "B", 1), BlobStatus.RESERVED_NON_ZERO, "reserved header byte")


def test_param_set_count_rule():
    header = bytearray(64)
    struct.pack_into("<4sHHIBBBB", header, 0, b"SNNW", 1, 64, 68, 1, 1, 0, 2)
    struct.pack_into("<3H", header, 22, 2, 2, 2)
    rejected(with_crc(bytes(header) + bytes(4)), BlobStatus.BAD_PARAM_SET_COUNT, "n_param_sets is 0")


def test_an_inactive_axis_may_name_any_parameter_set(make_params):
    data = write_blob(make_params(n_units=(4, 4, 8), n_sets=1, axis_mask=0b001))
    assert read_blob(patched(data, 18, "B", 7)).axis_param_set[2] == 7


def pathway_offset(set_index: int, term: int, units=(4, 4, 8)) -> int:
    sizes = [24 + 36 * n for n in units]
    return 64 + set_index * sum(sizes) + sum(sizes[:term])


def array_offset(set_index: int, term: int, field: int, unit: int, units=(4, 4, 8)) -> int:
    return pathway_offset(set_index, term, units) + 24 + 4 * (field * units[term] + unit)


def test_value_rules(blob):
    rejected(patched(blob, pathway_offset(1, 2) + 20, "<I", 1), BlobStatus.RESERVED_NON_ZERO, "reserved word")
    rejected(
        patched(blob, pathway_offset(0, 1), "<d", float("inf")), BlobStatus.NOT_FINITE, "input_scale is inf"
    )
    rejected(patched(blob, pathway_offset(0, 0) + 8, "<f", float("nan")), BlobStatus.NOT_FINITE, "tau is nan")
    rejected(
        patched(blob, array_offset(1, 1, 2, 3), "<f", float("nan")),
        BlobStatus.NOT_FINITE,
        "parameter set 1 pathway I: w_in[3] is nan",
    )
    rejected(patched(blob, array_offset(0, 2, 3, 5), "<f", 1.5), BlobStatus.BAD_DECAY, "decay_i[5] = 1.5")
    rejected(patched(blob, array_offset(0, 0, 4, 0), "<f", -0.25), BlobStatus.BAD_DECAY, "decay_v[0] = -0.25")
    rejected(
        patched(blob, array_offset(0, 1, 7, 2), "<f", -1.0),
        BlobStatus.BAD_COUNTER_BOUND,
        "counter_bound[2] = -1.0",
    )
    assert read_blob(patched(blob, array_offset(0, 2, 3, 5), "<f", 1.0)).param_sets[0].d.decay_i[5] == 1.0


def test_wrong_shape_for_a_fixed_target(blob):
    with pytest.raises(BlobError) as info:
        read_blob(blob, "upload", expect_units=DEFAULT_UNITS)
    assert info.value.code == BlobStatus.WRONG_SHAPE and "needs [80, 80, 160]" in str(info.value)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_c_header_compiles_to_the_same_bytes(blob, tmp_path):
    header = tmp_path / "default_blob.h"
    header.write_text(c_header(blob, "snn_default_blob", source="test"))
    program = tmp_path / "dump.c"
    program.write_text(
        '#include <stdio.h>\n#include "default_blob.h"\n'
        '_Static_assert(sizeof(snn_default_blob) == SNN_DEFAULT_BLOB_SIZE, "size");\n'
        "int main(void) { fwrite(snn_default_blob, 1, SNN_DEFAULT_BLOB_SIZE, stdout);\n"
        '  fprintf(stderr, "%u %d %d %d %u", SNN_DEFAULT_BLOB_CRC32, SNN_DEFAULT_BLOB_UNITS_P,'
        " SNN_DEFAULT_BLOB_UNITS_I, SNN_DEFAULT_BLOB_UNITS_D, SNN_DEFAULT_BLOB_N_PARAM_SETS); return 0; }\n"
    )
    binary = tmp_path / "dump"
    subprocess.run(["gcc", "-std=c11", "-Wall", "-Werror", "-o", binary, program], check=True, timeout=60)
    result = subprocess.run([binary], capture_output=True, timeout=30, check=True)
    assert result.stdout == blob
    assert result.stderr.decode().split() == [str(zlib.crc32(blob[:-4])), "4", "4", "8", "2"]


def test_c_header_refuses_a_bad_name_or_blob(blob):
    with pytest.raises(ValueError):
        c_header(blob, "9lives")
    with pytest.raises(BlobError):
        c_header(blob[:-1])
