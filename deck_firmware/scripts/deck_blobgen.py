#!/usr/bin/env python3
"""Weight blobs for the deck's own builds and tests, written by the project's one blob writer
(``training.snn.blob``, docs/weights-format.md).

``test`` makes the deck tests' fixed *test* blob: a deterministic, lively but untrained network of the
compiled shape (N = 80, 80, 160; 3 axes, 3 parameter sets, ctrhash32); the C++ unit tests compile it in
(build/generated/test_blob.h). The compiled-in default of the firmware is the project's default model,
not this blob (see the Makefile). ``authors`` writes the authors' flown network from ``model_v2.pt``
through the project's importer (``training.tinysnn``, GOLDEN.md §7). C headers of blobs come from the
project's one generator, ``training/snn/c_header.py`` (``blob_header.py``).

    deck_blobgen.py test OUT.bin
    deck_blobgen.py authors MODEL_V2_PT OUT.bin

Run it with the project's virtual environment (the Makefile passes ``PYTHON``), from any directory.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for `training`

from training.snn.blob import write_blob  # noqa: E402
from training.snn.params import InputKind, NetworkParams, ParamSet, PathwayParams, RngKind  # noqa: E402

K = 0.005  # input scale of the authors' network (docs/network.md step 0)


def _pathway(rs: np.random.RandomState, n: int, *, iwta: bool, scale: float, tau: float, out: float):
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0).astype(np.float32)
    pair_w = rs.uniform(0.3, 1.6, n // 2).astype(np.float32)
    pair_o = rs.uniform(0.001, 0.05, n // 2).astype(np.float32)
    add = np.full(n, 0.0012, np.float32) if iwta else np.zeros(n, np.float32)
    return PathwayParams(
        input_scale=scale,
        tau=tau,
        gain=rs.uniform(0.8, 1.8),
        out_scale=out,
        enc_offset=np.full(n, 0.5, np.float32),
        enc_slope=sign * rs.uniform(0.4, 1.0, n).astype(np.float32),
        w_in=np.repeat(pair_w, 2),
        decay_i=rs.uniform(0.05, 0.9, n).astype(np.float32),
        decay_v=rs.uniform(0.3, 0.95, n).astype(np.float32),
        theta0=np.ones(n, np.float32),
        thresh_add=add,
        counter_bound=np.where(add > 0, np.float32(1) / np.where(add > 0, add, 1), 0).astype(np.float32),
        w_out=np.repeat(pair_o, 2) * sign,
    )


def test_params(units: tuple[int, int, int] = (80, 80, 160), seed: int = 20260413) -> NetworkParams:
    """The deterministic stand-in network: 3 axes, 3 sets, ctrhash32 (np.random.RandomState is stable)."""
    rs = np.random.RandomState(7)
    sets = tuple(
        ParamSet(
            p=_pathway(rs, units[0], iwta=False, scale=-K, tau=0.5, out=-12000.0),
            i=_pathway(rs, units[1], iwta=True, scale=-K, tau=0.977874279, out=-10000.0),
            d=_pathway(rs, units[2], iwta=False, scale=K, tau=0.92, out=-10000.0),
        )
        for _ in range(3)
    )
    return NetworkParams(
        param_sets=sets,
        axis_param_set=(0, 1, 2),
        axis_mask=0b111,
        input_kind=(InputKind.ERROR, InputKind.ERROR, InputKind.MEASUREMENT),
        rng_kind=RngKind.CTRHASH32,
        rng_seed=seed,
    )


def test_blob(units: tuple[int, int, int] = (80, 80, 160), seed: int = 20260413) -> bytes:
    return write_blob(test_params(units, seed))


def authors_blob(model_path: str | Path) -> bytes:
    from training.tinysnn import import_tinysnn

    return write_blob(import_tinysnn(model_path))


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "test":
        Path(argv[1]).write_bytes(test_blob())
    elif len(argv) == 3 and argv[0] == "authors":
        Path(argv[2]).write_bytes(authors_blob(argv[1]))
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
