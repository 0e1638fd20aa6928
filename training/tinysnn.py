"""Import of the authors' flown network (tinysnn@f90c666, ``model_v2.pt``) as one setting of ours.

The mapping is ``../shared/data/tinysnn/GOLDEN.md`` §7, restated:

- every array element is deployed as ``f32(round(p, 6 decimals))`` (the authors' exporter printed
  ``'%.6f'`` into C headers and the compiler parsed it back), the three gains with 5 decimals, the readout
  leaks τ at full precision;
- pairs: neuron 2k and 2k+1 both take input weight W[k]; output weights +W[k] / −W[k]; the derivative's
  slow half (pairs 40…79) has the signs flipped, so its readout is "fast − slow";
- D's decays: neurons 0…79 from ``derivative.l1``, 80…159 from ``derivative.l2``;
- encoder: offset α = 0.5, slope ±β with β = 0.7 (hard-coded by the exporter), even units +β;
- I: threshold θ = 1 + a·t with a = ``integral.l1.neuron.add_t`` and counter bound B = f32(1 / a);
  P and D: θ = 1, no adaptation;
- settings: MT19937 with effective seed 12423534895 mod 2³² = 3833600303, roll and pitch run and share one
  parameter set (yaw never steps), P and I fed the error with input scale −0.005 (so x = 0.005·(m − r)
  as the authors compute it), D fed the measurement with +0.005, output scales −12000 / −10000 / −10000.

The checkpoint is read without torch by a restricted unpickler: it only rebuilds float32 tensors from
the archive's storages and ``collections.OrderedDict``; any other global in the pickle is refused, so a
hostile file cannot run code.
"""

from __future__ import annotations

import io
import pickle
import zipfile
import zlib
from collections import OrderedDict
from pathlib import Path

import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.files import MIB, format_size, read_input_bytes
from training.snn.params import InputKind, NetworkParams, ParamSet, PathwayParams, RngKind

F32 = np.float32
SEED_LITERAL = 12423534895
EFFECTIVE_SEED = SEED_LITERAL & 0xFFFFFFFF  # init_genrand keeps the low 32 bits: 3833600303
INPUT_SCALE = 0.005
OUT_SCALES = (-12000.0, -10000.0, -10000.0)
ALPHA = 0.5
BETA = 0.7
N_PAIRS = 40
# Bounds on the archive, checked before anything is inflated: model_v2.pt is 25 float32 arrays of at most
# 80 values in ~30 zip entries (a few KiB); a state dict of this network can never come near these.
MAX_PT_BYTES = 64 * MIB
MAX_ENTRIES = 1024
MAX_UNCOMPRESSED_BYTES = 64 * MIB

REQUIRED_KEYS = (
    "p_gain",
    "i_gain",
    "d_gain",
    "proportional.prop_input_weights",
    "proportional.prop_output_weights",
    "proportional.l1.neuron.leak_i",
    "proportional.l1.neuron.leak_v",
    "proportional.p_out.neuron.leak_v",
    "integral.integ_input_weights",
    "integral.integ_output_weights",
    "integral.l1.neuron.leak_i",
    "integral.l1.neuron.leak_v",
    "integral.l1.neuron.add_t",
    "integral.i_out.neuron.leak_v",
    "derivative.fast_weights",
    "derivative.slow_weights",
    "derivative.l1.neuron.leak_i",
    "derivative.l1.neuron.leak_v",
    "derivative.l2.neuron.leak_i",
    "derivative.l2.neuron.leak_v",
    "derivative.deriv_output_weights",
    "derivative.d_out.neuron.leak_v",
)


# ------------------------------------------------------------------------------------- reading the .pt


class _FloatStorage:
    """Stands in for ``torch.FloatStorage`` while unpickling."""


def _rebuild_tensor(storage, offset, size, stride, *_ignored):
    size = tuple(size)
    count = int(np.prod(size)) if size else 1
    expected = tuple(int(np.prod(size[i + 1 :])) for i in range(len(size)))
    if tuple(stride) != expected and count > 1:
        raise pickle.UnpicklingError("non-contiguous tensor")
    return storage[offset : offset + count].reshape(size)


def _rebuild_parameter(data, *_ignored):
    return data


class _StateDictUnpickler(pickle.Unpickler):
    _ALLOWED = {
        ("collections", "OrderedDict"): OrderedDict,
        ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
        ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
        ("torch", "FloatStorage"): _FloatStorage,
    }

    def __init__(self, file, archive: zipfile.ZipFile, prefix: str, path: Path) -> None:
        super().__init__(file)
        self._archive = archive
        self._prefix = prefix
        self._path = path

    def find_class(self, module: str, name: str):
        try:
            return self._ALLOWED[(module, name)]
        except KeyError:
            raise pickle.UnpicklingError(
                f"refusing {module}.{name} (only float32 state dicts are read)"
            ) from None

    def persistent_load(self, pid):
        if not (isinstance(pid, tuple) and len(pid) >= 3 and pid[0] == "storage" and pid[1] is _FloatStorage):
            raise pickle.UnpicklingError(f"unsupported storage {pid!r}")
        raw = _read_entry(self._archive, f"{self._prefix}/data/{pid[2]}", self._path)
        return np.frombuffer(raw, dtype="<f4")


def _read_entry(archive: zipfile.ZipFile, name: str, path: Path) -> bytes:
    """One entry, inflated to at most its declared size (already bounded by ``_check_archive``)."""
    info = archive.getinfo(name)  # KeyError when absent: reported by the caller
    with archive.open(info) as entry:
        data = entry.read(info.file_size + 1)
    if len(data) != info.file_size:
        raise zipfile.BadZipFile(f"entry {name} inflates to another size than its declared {info.file_size}")
    return data


def _check_archive(archive: zipfile.ZipFile, path: Path) -> None:
    """Refuse a zip bomb from its directory alone: too many entries or too much declared content."""
    entries = archive.infolist()
    if len(entries) > MAX_ENTRIES:
        raise UserFacingError(
            f"{path}: {len(entries)} zip entries; a state dict has far fewer (<= {MAX_ENTRIES})"
        )
    total = sum(info.file_size for info in entries)
    if total > MAX_UNCOMPRESSED_BYTES:
        raise UserFacingError(
            f"{path}: the archive inflates to {format_size(total)}; this network's state dict is a few KiB "
            f"(refused above {format_size(MAX_UNCOMPRESSED_BYTES)})"
        )


def read_state_dict(path: str | Path) -> dict[str, np.ndarray]:
    """The float32 arrays of a PyTorch zip checkpoint holding a plain state dict, read with bounds: the file
    is a regular file of at most ``MAX_PT_BYTES``, the archive has at most ``MAX_ENTRIES`` entries that
    inflate to at most ``MAX_UNCOMPRESSED_BYTES`` together."""
    path = Path(path)
    data = read_input_bytes(path, "a PyTorch checkpoint", MAX_PT_BYTES)
    # Everything a damaged or hostile archive can raise while it is read: zip structure and CRCs, inflate
    # errors, unknown compression methods, and a pickle calling the allowed functions with wrong arguments.
    damaged = (
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        zlib.error,
        KeyError,
        ValueError,
        TypeError,
        IndexError,
        AttributeError,
        EOFError,
        NotImplementedError,
        OverflowError,
        RecursionError,
        MemoryError,
        OSError,
    )
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except damaged as exc:
        raise UserFacingError(f"{path}: not a PyTorch zip checkpoint ({exc})") from None
    with archive:
        _check_archive(archive, path)
        pickles = [n for n in archive.namelist() if n.endswith("/data.pkl")]
        if len(pickles) != 1:
            raise UserFacingError(f"{path}: not a PyTorch zip checkpoint (expected one */data.pkl)")
        prefix = pickles[0][: -len("/data.pkl")]
        try:
            pickled = _read_entry(archive, pickles[0], path)
            state = _StateDictUnpickler(io.BytesIO(pickled), archive, prefix, path).load()
        except damaged as exc:
            raise UserFacingError(
                f"{path}: cannot read the state dict: {type(exc).__name__}: {exc}"
            ) from None
    if not isinstance(state, dict):
        raise UserFacingError(f"{path}: holds a {type(state).__name__}, not a state dict")
    try:
        return {str(k): np.array(v, dtype=F32) for k, v in state.items()}
    except (TypeError, ValueError) as exc:
        raise UserFacingError(f"{path}: a state dict entry is not an array of numbers ({exc})") from None


# ----------------------------------------------------------------------------------------- the mapping


def round_decimals(values, decimals: int) -> np.ndarray:
    """``f32(float(format(p, '.<d>f')))`` per element: the authors' header round trip."""
    flat = np.asarray(values, dtype=F32).ravel()
    return np.array([float(format(float(p), f".{decimals}f")) for p in flat], dtype=F32)


def _pairs_in(weights: np.ndarray) -> np.ndarray:
    """Both neurons of pair k take W[k]."""
    return np.repeat(weights, 2)


def _pairs_out(weights: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """wo_2k = sign_k·W[k], wo_2k+1 = −sign_k·W[k] (negation is exact, so it commutes with the rounding)."""
    signed = (weights * sign).astype(F32)
    return np.stack([signed, -signed], axis=1).ravel()


def _encoder(n: int) -> tuple[np.ndarray, np.ndarray]:
    slope = np.where(np.arange(n) % 2 == 0, F32(BETA), -F32(BETA)).astype(F32)
    return np.full(n, F32(ALPHA)), slope


def _pathway(
    input_scale: float, tau, gain, out_scale: float, w_in, decay_i, decay_v, w_out, thresh_add=None
) -> PathwayParams:
    n = len(w_in)
    offset, slope = _encoder(n)
    if thresh_add is None:
        thresh_add = np.zeros(n, dtype=F32)
        bound = np.zeros(n, dtype=F32)
    else:
        bound = (F32(1.0) / thresh_add).astype(F32)  # an f32 division, as the authors' C computes it
    return PathwayParams(
        input_scale=input_scale,
        tau=tau,
        gain=gain,
        out_scale=out_scale,
        enc_offset=offset,
        enc_slope=slope,
        w_in=w_in,
        decay_i=decay_i,
        decay_v=decay_v,
        theta0=np.ones(n, dtype=F32),
        thresh_add=thresh_add,
        counter_bound=bound,
        w_out=w_out,
    )


def _check_shapes(state: dict[str, np.ndarray], path: Path) -> None:
    missing = [k for k in REQUIRED_KEYS if k not in state]
    if missing:
        raise UserFacingError(f"{path}: not a tinysnn model_v2 state dict: missing {', '.join(missing)}")
    expected = {k: (1,) for k in ("p_gain", "i_gain", "d_gain")}
    expected.update({k: (1,) for k in REQUIRED_KEYS if k.endswith("out.neuron.leak_v")})
    expected.update({k: (N_PAIRS,) for k in REQUIRED_KEYS if k.endswith("_weights")})
    expected["derivative.deriv_output_weights"] = (2 * N_PAIRS,)
    expected.update({k: (2 * N_PAIRS,) for k in REQUIRED_KEYS if ".l1." in k or ".l2." in k})
    for key, shape in expected.items():
        if state[key].shape != shape:
            raise UserFacingError(f"{path}: {key} has shape {state[key].shape}, expected {shape}")
        if not np.all(np.isfinite(state[key])):
            raise UserFacingError(f"{path}: {key} holds a non-finite value")


def params_from_state_dict(state: dict[str, np.ndarray], path: Path = Path("<state dict>")) -> NetworkParams:
    """The authors' network as ``NetworkParams`` (mapping in the module docstring)."""
    _check_shapes(state, path)

    def r6(key):
        return round_decimals(state[key], 6)

    def tau(key):
        return F32(state[key][0])

    if np.any(r6("integral.l1.neuron.add_t") <= 0):
        raise UserFacingError(
            f"{path}: integral.l1.neuron.add_t must be positive (it sets the counter bound)"
        )
    gains = [round_decimals(state[f"{t}_gain"], 5)[0] for t in ("p", "i", "d")]
    plus = np.ones(N_PAIRS, dtype=F32)
    p = _pathway(
        -INPUT_SCALE,
        tau("proportional.p_out.neuron.leak_v"),
        gains[0],
        OUT_SCALES[0],
        _pairs_in(r6("proportional.prop_input_weights")),
        r6("proportional.l1.neuron.leak_i"),
        r6("proportional.l1.neuron.leak_v"),
        _pairs_out(r6("proportional.prop_output_weights"), plus),
    )
    i = _pathway(
        -INPUT_SCALE,
        tau("integral.i_out.neuron.leak_v"),
        gains[1],
        OUT_SCALES[1],
        _pairs_in(r6("integral.integ_input_weights")),
        r6("integral.l1.neuron.leak_i"),
        r6("integral.l1.neuron.leak_v"),
        _pairs_out(r6("integral.integ_output_weights"), plus),
        thresh_add=r6("integral.l1.neuron.add_t"),
    )
    fast_slow_sign = np.concatenate([plus, -plus])
    d = _pathway(
        INPUT_SCALE,
        tau("derivative.d_out.neuron.leak_v"),
        gains[2],
        OUT_SCALES[2],
        np.concatenate([_pairs_in(r6("derivative.fast_weights")), _pairs_in(r6("derivative.slow_weights"))]),
        np.concatenate([r6("derivative.l1.neuron.leak_i"), r6("derivative.l2.neuron.leak_i")]),
        np.concatenate([r6("derivative.l1.neuron.leak_v"), r6("derivative.l2.neuron.leak_v")]),
        _pairs_out(r6("derivative.deriv_output_weights"), fast_slow_sign),
    )
    return NetworkParams(
        param_sets=(ParamSet(p, i, d),),
        axis_param_set=(0, 0, 0),
        axis_mask=0b011,
        iwta_mask=0b010,
        input_kind=(InputKind.ERROR, InputKind.ERROR, InputKind.MEASUREMENT),
        rng_kind=RngKind.MT19937,
        rng_seed=EFFECTIVE_SEED,
        param_decimals=6,
    )


def import_tinysnn(path: str | Path) -> NetworkParams:
    """Read ``model_v2.pt`` and map it (GOLDEN.md §7)."""
    path = Path(path)
    return params_from_state_dict(read_state_dict(path), path)
