"""The weight store on the real littlefs, with the Teensy 4.0's program-flash geometry.

``store_trace`` records the C++ WeightStore's file calls (two uploads of the default model, boots in
between); ``deck_firmware/scripts/littlefs_store.py`` replays them through littlefs-python (littlefs
2.11, writing the on-disk format 2.0 of the Teensy's bundled littlefs 2.4) as PJRC's LittleFS library
issues them, with LittleFS_Program's configuration: read/program/cache 128 B, block_cycles 800, and
blocks of 32 KB (the Teensy 4.0's, erased with the 32 KB block erase) or 4 KB (sector erase).

Power is cut before every block erase and program of an upload, and also half way through each (a torn
program, a half-erased block): the file system must still mount (LittleFS_Program would otherwise
format it) and the stored file must be, byte for byte, the old one or the new one.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from neurocf_common.paths import DECK_FIRMWARE, DEFAULT_MODEL_WEIGHTS

spec = importlib.util.spec_from_file_location(
    "littlefs_store", DECK_FIRMWARE / "scripts" / "littlefs_store.py"
)
store = importlib.util.module_from_spec(spec)
sys.modules["littlefs_store"] = store  # dataclasses look their module up there
spec.loader.exec_module(store)

GEOMETRIES = [store.TEENSY40_BLOCK, store.SECTOR_BLOCK]


@pytest.fixture(scope="module")
def trace(deck_host, tmp_path_factory):
    out = tmp_path_factory.mktemp("trace") / "trace.jsonl"
    with out.open("w") as f:
        subprocess.run([str(deck_host / "store_trace"), str(DEFAULT_MODEL_WEIGHTS)], stdout=f, check=True)
    return store.load_trace(out)


def stored_after(trace, n: int) -> bytes:
    return bytes.fromhex(next(e for e in trace if e.get("mark") == "committed" and e["n"] == n)["stored"])


def test_the_trace_is_the_stores_sequence(trace):
    """What the replay relies on: one sequential file and a rename per upload, nothing else written."""
    _, uploads = store.split_uploads(trace)
    assert len(uploads) == 2
    for calls in uploads:
        writes = [e["op"] for e in calls if e["op"] in ("create", "append", "close", "rename", "remove")]
        assert writes[0] == "create" and writes[-2:] == ["close", "rename"]
        assert set(writes[1:-2]) == {"append"}  # the header, then each chunk in order
        assert all(e["op"] != "create" or e["path"] == "/upload.tmp" for e in calls)
    assert [e["source"] for e in trace if e.get("mark") == "boot"] == [1, 0, 0]  # none stored, then uploaded


@pytest.mark.parametrize("block_size", GEOMETRIES)
def test_replay_on_real_littlefs_reads_back_what_the_store_read(trace, block_size):
    flash = store.Flash(block_size)
    fs = store.TeensyFs(flash)
    fs.begin()
    assert fs.formatted  # a blank flash: LittleFS_Program formats it once
    store.replay(trace, fs)  # every size and read must return what the store got from its RAM files
    assert fs.read_all("/weights.bin") == stored_after(trace, 2)
    assert fs.file_size("/upload.tmp") == -1
    again = store.TeensyFs(store.Flash(block_size, image=bytes(flash.buffer)))
    again.begin(allow_format=False)  # a reboot mounts it without formatting
    assert again.read_all("/weights.bin") == stored_after(trace, 2)


def cut_images(op: store.FlashOp, block_size: int) -> list[bytes]:
    """The flash if power fails just before ``op``, and half way through it."""
    torn = bytearray(op.before)
    start = op.block * block_size + op.off
    if op.kind == "prog":
        half = op.data[: len(op.data) // 2]
        for i, b in enumerate(half):
            torn[start + i] &= b
    else:
        torn[start : start + block_size // 2] = b"\xff" * (block_size // 2)
    return [op.before, bytes(torn)]


def cut_sweep(before: list[dict], calls: list[dict], block_size: int, new: bytes) -> dict:
    """Replays ``before``, then ``calls`` with power cut before and inside each of their flash operations;
    counts which weights each cut leaves stored: "old", "new" or "neither" (a failed mount counts as
    neither: LittleFS_Program would format)."""
    flash = store.Flash(block_size)
    fs = store.TeensyFs(flash)
    fs.begin()
    store.replay(before, fs)
    old = fs.read_all("/weights.bin")  # None before the first upload: the built-in weights run
    flash.record = []
    store.replay(calls, fs)
    ops, flash.record = flash.record, None
    assert fs.read_all("/weights.bin") == new
    outcomes = {"old": 0, "new": 0, "neither": 0, "ops": len(ops)}
    for op in ops:
        for image in cut_images(op, block_size):
            after = store.TeensyFs(store.Flash(block_size, image=image))
            try:
                after.begin(allow_format=False)
                got = after.read_all("/weights.bin")
            except store.MountFailed:
                got = b"unmountable"
            outcomes["old" if got == old else "new" if got == new else "neither"] += 1
    return outcomes


@pytest.mark.parametrize("block_size", GEOMETRIES)
@pytest.mark.parametrize("upload", [1, 2])
def test_power_cut_at_every_erase_and_program_keeps_old_or_new_weights(trace, block_size, upload):
    head, uploads = store.split_uploads(trace)
    before = head + [e for calls in uploads[: upload - 1] for e in calls]
    outcomes = cut_sweep(before, uploads[upload - 1], block_size, stored_after(trace, upload))
    assert outcomes["ops"] > 100  # every program and erase of the upload is a cut point
    assert outcomes["neither"] == 0, outcomes
    assert outcomes["old"] > 0 and outcomes["new"] > 0  # the commit point lies inside the sweep


def test_the_cut_sweep_catches_a_store_that_rewrites_the_file_in_place(trace):
    """The same sweep on the sequence without the rename (the upload written straight over the stored
    file) finds cuts that leave neither weights: the check can fail."""
    head, uploads = store.split_uploads(trace)
    in_place = [
        {**e, "path": "/weights.bin"} if e.get("path") == "/upload.tmp" else e
        for e in uploads[1]
        if e["op"] != "rename"
    ]
    outcomes = cut_sweep(head + uploads[0], in_place, store.TEENSY40_BLOCK, stored_after(trace, 2))
    assert outcomes["neither"] > 0, outcomes


@pytest.mark.parametrize("block_size", GEOMETRIES)
def test_an_upload_erases_and_programs_far_less_than_the_old_sequence(trace, block_size):
    figures = store.measure(trace, block_size)
    blocks_per_file = -(-(len(stored_after(trace, 1))) // block_size)
    for after, before in zip(figures["after"], figures["before"], strict=True):
        # the file's data blocks, at most one metadata block more; before: the 36 KB pre-fill and one
        # rewrite of the slot file's tail per chunk
        assert after["erases"] <= blocks_per_file + 1 < before["erases"] // 20
        # about the file's bytes once, in 128-byte programs, plus metadata commits
        assert after["prog_bytes"] < 1.1 * figures["blob_bytes"] + 2048
        assert before["prog_bytes"] > 40 * after["prog_bytes"]


@pytest.mark.parametrize("block_size", GEOMETRIES)
def test_many_uploads_bound_the_erases_within_one_file_call(trace, block_size):
    """Wear levelling (block_cycles 800) and metadata compaction happen inside single littlefs calls; over
    120 uploads the most erases one store call causes stays small. With a watchdog feed before every erase
    and program (teensy/src/main.cpp), the time between two feeds is one flash operation regardless."""
    head, uploads = store.split_uploads(trace)
    flash = store.Flash(block_size)
    fs = store.TeensyFs(flash)
    fs.begin()
    store.replay(head, fs)
    worst = {"erases": 0, "programs": 0}
    for k in range(120):
        for ev in uploads[k % 2]:
            before = store.Counts(**flash.counts.__dict__)
            store.replay([ev], fs)
            d = flash.counts.minus(before)
            worst = {"erases": max(worst["erases"], d.erases), "programs": max(worst["programs"], d.programs)}
    assert fs.read_all("/weights.bin") == stored_after(trace, 2)
    assert 1 <= worst["erases"] <= 3, worst
    assert worst["programs"] <= 300, worst
