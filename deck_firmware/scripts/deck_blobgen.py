#!/usr/bin/env python3
"""Weight blobs (docs/weights-format.md, v1) for the deck's own builds and tests.

``test`` makes the deck tests' fixed *test* blob: a deterministic, lively but untrained network of the
compiled shape (N = 80, 80, 160; 3 axes, 3 parameter sets, ctrhash32); the C++ unit tests compile it in
(build/generated/test_blob.h). The compiled-in default of the firmware is the project's default model,
not this blob (see the Makefile). ``authors`` rebuilds the authors' flown network from ``model_v2.pt``
by the rules of GOLDEN.md §7 (6-decimal rounding, 5 for the gains; roll and pitch share one set; mt19937
with the effective seed 3833600303). C headers of blobs come from the project's one generator,
``training/snn/c_header.py`` (``blob_header.py``).

    deck_blobgen.py test OUT.bin
    deck_blobgen.py authors MODEL_V2_PT OUT.bin        (needs torch)

The encoder here is independent of ``training.snn.blob`` on purpose: it is the deck's own check of the
format. Only numpy (and torch for ``authors``) is needed.
"""

from __future__ import annotations

import struct
import sys
import zlib
from pathlib import Path

import numpy as np

ARRAYS = (
    "enc_offset",
    "enc_slope",
    "w_in",
    "decay_i",
    "decay_v",
    "theta0",
    "thresh_add",
    "counter_bound",
    "w_out",
)
AUTHORS_SEED = 3833600303  # 12423534895 mod 2**32
K = 0.005  # the f64 nearest to 0.005


def encode_pathway(pw: dict) -> bytes:
    n = len(pw["w_in"])
    head = struct.pack("<dfffI", pw["input_scale"], pw["tau"], pw["gain"], pw["out_scale"], 0)
    body = b"".join(np.asarray(pw[name], dtype="<f4").reshape(n).tobytes() for name in ARRAYS)
    return head + body


def encode_blob(
    sets: list[dict],
    *,
    rng_kind: int,
    axis_mask: int,
    axis_param_set: tuple[int, int, int],
    iwta_mask: int = 0b010,
    input_kind: tuple[int, int, int] = (0, 0, 1),
    seed: int = 1,
    param_decimals: int = 0,
    model_id: bytes = bytes(16),
) -> bytes:
    """A blob of ``sets`` (each a dict of pathways "p", "i", "d", each a dict of fields)."""
    units = [len(sets[0][t]["w_in"]) for t in "pid"]
    body = b"".join(encode_pathway(s[t]) for s in sets for t in "pid")
    total = 64 + len(body) + 4
    header = (
        b"SNNW"
        + struct.pack("<HHI", 1, 64, total)
        + bytes([rng_kind, axis_mask, len(sets), iwta_mask, *axis_param_set, *input_kind])
        + struct.pack("<3HI", *units, seed & 0xFFFFFFFF)
        + bytes([param_decimals, 0, 0, 0])
        + model_id
        + bytes(12)
    )
    assert len(header) == 64
    data = header + body
    return data + struct.pack("<I", zlib.crc32(data))


def _pathway(rs: np.random.RandomState, n: int, *, iwta: bool, scale: float, tau: float, out: float) -> dict:
    f = np.float32
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0).astype(np.float32)
    pair_w = rs.uniform(0.3, 1.6, n // 2).astype(np.float32)
    pair_o = rs.uniform(0.001, 0.05, n // 2).astype(np.float32)
    add = np.full(n, 0.0012, np.float32) if iwta else np.zeros(n, np.float32)
    return {
        "input_scale": scale,
        "tau": f(tau),
        "gain": f(rs.uniform(0.8, 1.8)),
        "out_scale": f(out),
        "enc_offset": np.full(n, 0.5, np.float32),
        "enc_slope": sign * rs.uniform(0.4, 1.0, n).astype(np.float32),
        "w_in": np.repeat(pair_w, 2),
        "decay_i": rs.uniform(0.05, 0.9, n).astype(np.float32),
        "decay_v": rs.uniform(0.3, 0.95, n).astype(np.float32),
        "theta0": np.ones(n, np.float32),
        "thresh_add": add,
        "counter_bound": np.where(add > 0, np.float32(1) / np.where(add > 0, add, 1), 0).astype(np.float32),
        "w_out": np.repeat(pair_o, 2) * sign,
    }


def test_blob(units: tuple[int, int, int] = (80, 80, 160), seed: int = 20260413) -> bytes:
    """The deterministic stand-in default: 3 axes, 3 sets, ctrhash32 (np.random.RandomState is stable)."""
    rs = np.random.RandomState(7)
    sets = [
        {
            "p": _pathway(rs, units[0], iwta=False, scale=-K, tau=0.5, out=-12000.0),
            "i": _pathway(rs, units[1], iwta=True, scale=-K, tau=0.977874279, out=-10000.0),
            "d": _pathway(rs, units[2], iwta=False, scale=K, tau=0.92, out=-10000.0),
        }
        for _ in range(3)
    ]
    return encode_blob(sets, rng_kind=1, axis_mask=0b111, axis_param_set=(0, 1, 2), seed=seed)


def _deployed(values, decimals: int = 6) -> np.ndarray:
    """GOLDEN.md §7: f32(round_to_d_decimals(p)), as the authors' header exporter wrote them."""
    return np.array(
        [np.float32(float(format(float(v), f".{decimals}f"))) for v in np.ravel(values)], np.float32
    )


def authors_blob(model_path: str | Path) -> bytes:
    """The authors' flown network (tinysnn@f90c666, model_v2) as a blob; rules from GOLDEN.md §7."""
    import torch  # only this command needs it

    sd = {
        k: v.detach().numpy()
        for k, v in torch.load(model_path, map_location="cpu", weights_only=True).items()
    }
    f = np.float32
    n = 80
    sign80 = np.where(np.arange(n) % 2 == 0, 1.0, -1.0).astype(np.float32)

    def plain(n_units: int) -> dict:
        s = np.where(np.arange(n_units) % 2 == 0, 1.0, -1.0).astype(np.float32)
        return {
            "enc_offset": np.full(n_units, f(0.5)),
            "enc_slope": s * f(0.7),
            "theta0": np.ones(n_units, np.float32),
            "thresh_add": np.zeros(n_units, np.float32),
            "counter_bound": np.zeros(n_units, np.float32),
        }

    p = plain(n) | {
        "input_scale": -K,
        "tau": f(sd["proportional.p_out.neuron.leak_v"][0]),
        "gain": _deployed(sd["p_gain"], 5)[0],
        "out_scale": f(-12000),
        "w_in": np.repeat(_deployed(sd["proportional.prop_input_weights"]), 2),
        "decay_i": _deployed(sd["proportional.l1.neuron.leak_i"]),
        "decay_v": _deployed(sd["proportional.l1.neuron.leak_v"]),
        "w_out": np.repeat(_deployed(sd["proportional.prop_output_weights"]), 2) * sign80,
    }
    add = _deployed(sd["integral.l1.neuron.add_t"])
    i = plain(n) | {
        "input_scale": -K,
        "tau": f(sd["integral.i_out.neuron.leak_v"][0]),
        "gain": _deployed(sd["i_gain"], 5)[0],
        "out_scale": f(-10000),
        "w_in": np.repeat(_deployed(sd["integral.integ_input_weights"]), 2),
        "decay_i": _deployed(sd["integral.l1.neuron.leak_i"]),
        "decay_v": _deployed(sd["integral.l1.neuron.leak_v"]),
        "thresh_add": add,
        "counter_bound": (np.float32(1) / add).astype(np.float32),
        "w_out": np.repeat(_deployed(sd["integral.integ_output_weights"]), 2) * sign80,
    }
    dw = _deployed(sd["derivative.deriv_output_weights"])  # [80], pair k
    pair_sign = np.where(np.arange(80) < 40, 1.0, -1.0).astype(np.float32)
    d_out = np.stack([dw * pair_sign, -dw * pair_sign], axis=1).reshape(160)
    d = plain(160) | {
        "input_scale": K,
        "tau": f(sd["derivative.d_out.neuron.leak_v"][0]),
        "gain": _deployed(sd["d_gain"], 5)[0],
        "out_scale": f(-10000),
        "w_in": np.concatenate(
            [
                np.repeat(_deployed(sd["derivative.fast_weights"]), 2),
                np.repeat(_deployed(sd["derivative.slow_weights"]), 2),
            ]
        ),
        "decay_i": np.concatenate(
            [_deployed(sd["derivative.l1.neuron.leak_i"]), _deployed(sd["derivative.l2.neuron.leak_i"])]
        ),
        "decay_v": np.concatenate(
            [_deployed(sd["derivative.l1.neuron.leak_v"]), _deployed(sd["derivative.l2.neuron.leak_v"])]
        ),
        "w_out": d_out,
    }
    return encode_blob(
        [{"p": p, "i": i, "d": d}],
        rng_kind=0,
        axis_mask=0b011,
        axis_param_set=(0, 0, 0),
        seed=AUTHORS_SEED,
        param_decimals=6,
    )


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
