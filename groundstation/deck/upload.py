"""Uploading weights to the deck with every check the ground station can make.

1. Shape: the deck's firmware is compiled for one (n_P, n_I, n_D) (IDENTIFY); a blob of another shape
   would be refused at commit with blob status 18 "wrong shape", so it is refused before sending, with
   both shapes named.
2. Transfer and commit: ``DeckClient.upload`` (per-chunk CRCs, whole-blob CRC, the deck's own complete
   validation and flash read-back, then the switch).
3. Read-back: the active slot is read back over USB and must equal the blob byte for byte, and IDENTIFY
   must report the blob's CRC field and size. Only then is the upload reported as done.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from groundstation.deck.weights import DeckWeights
from neurocf_common.protocols import usb
from neurocf_common.protocols.usb_client import DeckClient, DeckError


@dataclass(frozen=True)
class UploadReport:
    slot: int
    generation: int
    blob_crc: int
    size: int


def upload_verified(
    deck: DeckClient,
    weights: DeckWeights,
    progress: Callable[[int, int], None] | None = None,
    check_shape: bool = True,
) -> UploadReport:
    if check_shape:
        ident = deck.identify()
        shape = tuple(weights.params.n_units)
        if shape != tuple(ident.n_units):
            raise DeckError(
                f"{weights.name}: the blob's shape (P, I, D units) = {shape} is not the shape the deck's "
                f"firmware is compiled for, {tuple(ident.n_units)}; the deck would reject it (blob status 18 "
                "'wrong shape') and keep its weights. Train or export a network of the deck's shape, or "
                "rebuild the deck firmware with -DSNN_UNITS_P/_I/_D"
            )
    result = deck.upload(weights.blob, progress=progress)
    stored = deck.read_blob(usb.SLOT_ACTIVE)
    ident = deck.identify()
    blob_field = int.from_bytes(weights.blob[-4:], "little")
    if stored != weights.blob or (ident.blob_crc, ident.blob_size) != (blob_field, len(weights.blob)):
        raise DeckError(
            f"read-back failed: the deck's active blob ({ident.blob_size} bytes, CRC 0x{ident.blob_crc:08X}) "
            f"is not the one uploaded ({len(weights.blob)} bytes, CRC 0x{blob_field:08X})"
        )
    return UploadReport(result.slot, result.generation, blob_field, len(weights.blob))
