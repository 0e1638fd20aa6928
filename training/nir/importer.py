"""A NIR graph written by ``training.nir.export`` back to ``NetworkParams``: ``graph_to_params``.

Every parameter comes from the standard NIR fields where NIR has one (weights, time constants, thresholds,
scales) and from metadata where it has none (encoder, threshold adaptation, settings), so the exported
graph is the one source. The inverse of ``mapping`` rounds once to f32 and restores the exported arrays
bit for bit; each structural assumption is checked, and a graph that breaks one is refused with the
subgraph, node and rule named (``GraphError``), never half imported.
"""

from __future__ import annotations

from pathlib import Path

import nir
import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.files import MIB, check_input_file, format_size
from training.nir import mapping
from training.nir.export import FORMAT, FORMAT_VERSION, PATHWAY_NODES
from training.snn.iwta_ref import partner_index
from training.snn.params import (
    ARRAY_FIELDS,
    AXES,
    TERMS,
    InputKind,
    NetworkParams,
    ParamSet,
    PathwayParams,
    RngKind,
)

F32 = np.float32
NODE_TYPES = {
    "input": nir.Input,
    "w_in": nir.Linear,
    "lif": nir.CubaLIF,
    "w_out": nir.Linear,
    "readout": nir.LI,
    "gain": nir.Scale,
    "out_scale": nir.Scale,
    "output": nir.Output,
}
# Bounds checked before nir.read loads anything: an export of this network is a few hundred KiB with a
# few hundred datasets; HDF5 can compress, so the datasets' inflated sizes are summed from their shapes.
MAX_NIR_BYTES = 64 * MIB
MAX_NIR_DATASETS = 10_000
MAX_NIR_CONTENT_BYTES = 256 * MIB
RTOL = 1e-9  # r and w_in are derived from τ in f64; anything further off is not this project's mapping
DECAY_ATOL = 1e-12  # τ carries a decay to a few f64 ulps of 1; the metadata holds its exact f32 bits


class GraphError(UserFacingError):
    """A NIR graph that is not an export of this project's network (or is damaged)."""


def read_graph(path: str | Path) -> nir.NIRGraph:
    """``nir.read`` with its failures (not HDF5, unknown node type, broken types) as one clear error."""
    path = Path(path)
    try:
        check_input_file(path, "a NIR file", MAX_NIR_BYTES)
    except UserFacingError as exc:
        raise GraphError(str(exc)) from None
    _check_hdf5_content(path)
    try:
        return nir.read(path)
    except Exception as exc:  # h5py, nir's own asserts and type checks all raise different types
        raise GraphError(f"{path}: not a readable NIR file ({type(exc).__name__}: {exc})") from None


def _check_hdf5_content(path: Path) -> None:
    """Refuse an HDF5 file whose datasets would inflate beyond the bounds, from their shapes alone."""
    import h5py

    totals = {"datasets": 0, "bytes": 0}

    def visit(_name: str, item) -> None:
        if isinstance(item, h5py.Dataset):
            totals["datasets"] += 1
            totals["bytes"] += int(item.size or 0) * int(item.dtype.itemsize)

    try:
        with h5py.File(path, "r") as handle:
            handle.visititems(visit)
    except Exception as exc:  # h5py raises OSError, KeyError, ValueError, RuntimeError... for damage
        raise GraphError(f"{path}: not a readable NIR file ({type(exc).__name__}: {exc})") from None
    if totals["datasets"] > MAX_NIR_DATASETS or totals["bytes"] > MAX_NIR_CONTENT_BYTES:
        raise GraphError(
            f"{path}: {totals['datasets']} datasets inflating to {format_size(totals['bytes'])}; an export "
            f"of this network is far smaller (refused above {MAX_NIR_DATASETS} or "
            f"{format_size(MAX_NIR_CONTENT_BYTES)})"
        )


def _check_finite(source: str, params: NetworkParams) -> None:
    """Every deployed number finite: a NaN or inf weight is refused here, not by every later reader."""
    for index, param_set in enumerate(params.param_sets):
        for term in TERMS:
            pathway = param_set.pathway(term)
            for name in ("input_scale", "tau", "gain", "out_scale", *ARRAY_FIELDS):
                values = np.asarray(getattr(pathway, name), dtype=np.float64)
                if not np.all(np.isfinite(values)):
                    raise GraphError(
                        f"{source}: parameter set {index} pathway {term}: {name} is NaN or infinite"
                    )


def import_nir(path: str | Path) -> NetworkParams:
    """Read a NIR file written by ``export_nir`` and rebuild its ``NetworkParams``."""
    graph = read_graph(path)
    try:
        return graph_to_params(graph, str(path))
    except GraphError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError) as exc:
        # metadata of the wrong type (a string where a number belongs, ...): damaged, not ours
        raise GraphError(
            f"{path}: not an export of this project's network ({type(exc).__name__}: {exc})"
        ) from None


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _meta(where: str, meta: dict, key: str):
    if key not in meta:
        raise GraphError(f"{where}: metadata has no {key!r}")
    return meta[key]


def _array(where: str, value, shape: tuple[int, ...], dtype=F32) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != shape:
        raise GraphError(f"{where}: shape {arr.shape}, expected {shape}")
    if dtype is F32 and arr.dtype != F32:
        raise GraphError(f"{where}: stored as {arr.dtype}, expected float32 (the deployed values)")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise GraphError(f"{where}: holds a NaN or infinite value; a deployed network has finite numbers")
    return arr.astype(dtype)


def _close(where: str, actual, expected) -> None:
    actual, expected = np.asarray(actual, np.float64), np.asarray(expected, np.float64)
    if not np.allclose(actual, expected, rtol=RTOL, atol=0.0, equal_nan=False) and not np.array_equal(
        actual, expected
    ):
        worst = int(np.argmax(np.abs(actual - expected)))
        raise GraphError(
            f"{where}: {actual.flat[worst]!r} where this project's mapping gives {expected.flat[worst]!r} "
            "(see docs/nir.md, 'The mapping')"
        )


def _decay(where: str, tau: np.ndarray, exact, dt: float) -> np.ndarray:
    """The decay τ stands for, with the exact bits from metadata when both agree (they must)."""
    from_tau = mapping.decay_from_tau(tau, dt)
    exact = _array(where, exact, from_tau.shape)
    off = np.abs(from_tau.astype(np.float64) - exact.astype(np.float64))
    if np.any(off > np.maximum(DECAY_ATOL, np.spacing(np.abs(exact)).astype(np.float64))):
        worst = int(np.argmax(off))
        raise GraphError(
            f"{where}: the time constant gives the decay {from_tau[worst]!r} but the metadata says "
            f"{exact[worst]!r} (was one of them edited?)"
        )
    return exact


def _input_weights(where: str, weight: np.ndarray, iwta: bool) -> np.ndarray:
    """w from ``W`` (diagonal, plus ``W[j, partner(j)] = W[j, j]`` for IWTA); anything else is refused."""
    n = weight.shape[0]
    rows = np.arange(n)
    w = weight[rows, rows].copy()
    expected = np.zeros_like(weight)
    expected[rows, rows] = w
    if iwta:
        expected[rows, partner_index(n)] = w
    if not np.array_equal(weight, expected):
        bad = np.argwhere(weight != expected)[0]
        shape = "diagonal with each row's pair partner equal to it" if iwta else "diagonal"
        raise GraphError(f"{where}: weight[{bad[0]}, {bad[1]}] breaks the {shape} structure our network has")
    return w


def _pathway(where: str, sub: nir.NIRGraph, dt: float, iwta: bool) -> tuple[PathwayParams, dict]:
    missing = [k for k in PATHWAY_NODES if k not in sub.nodes]
    if missing or len(sub.nodes) != len(PATHWAY_NODES):
        raise GraphError(f"{where}: expected the nodes {list(PATHWAY_NODES)}, found {sorted(sub.nodes)}")
    for name, kind in NODE_TYPES.items():
        if type(sub.nodes[name]) is not kind:
            raise GraphError(f"{where}/{name}: is {type(sub.nodes[name]).__name__}, expected {kind.__name__}")
    chain = list(zip(PATHWAY_NODES[:-1], PATHWAY_NODES[1:], strict=True))
    if sorted(map(tuple, sub.edges)) != sorted(chain):
        raise GraphError(f"{where}: edges {sub.edges} are not the chain {' -> '.join(PATHWAY_NODES)}")
    lif: nir.CubaLIF = sub.nodes["lif"]
    n = int(np.asarray(lif.v_threshold).shape[0])
    w_in = _input_weights(
        f"{where}/w_in", _array(f"{where}/w_in.weight", sub.nodes["w_in"].weight, (n, n)), iwta
    )
    tau_syn = _array(f"{where}/lif.tau_syn", lif.tau_syn, (n,), np.float64)
    tau_mem = _array(f"{where}/lif.tau_mem", lif.tau_mem, (n,), np.float64)
    _close(f"{where}/lif.r", lif.r, mapping.unit_gain(tau_mem, dt))
    _close(f"{where}/lif.w_in", lif.w_in, mapping.unit_gain(tau_syn, dt))
    for field in ("v_leak", "v_reset"):
        if np.any(np.asarray(getattr(lif, field)) != 0):
            raise GraphError(f"{where}/lif.{field}: must be 0 (resting potential 0, reset by subtraction)")
    if _text(lif.metadata.get("reset", "")) != "subtract":
        raise GraphError(f"{where}/lif: metadata reset is not 'subtract'")
    adaptation = _meta(f"{where}/lif", lif.metadata, "threshold_adaptation")
    if bool(_meta(f"{where}/lif.threshold_adaptation", adaptation, "active")) != iwta:
        raise GraphError(f"{where}/lif: threshold_adaptation.active disagrees with the graph's iwta_mask")
    readout: nir.LI = sub.nodes["readout"]
    _close(f"{where}/readout.r", readout.r, [1.0])
    if np.any(np.asarray(readout.v_leak) != 0):
        raise GraphError(f"{where}/readout.v_leak: must be 0")
    encoder = _meta(where, sub.metadata, "encoder")
    kind_name = _text(_meta(f"{where}.encoder", encoder, "input_kind")).upper()
    if kind_name not in InputKind.__members__:
        raise GraphError(
            f"{where}: encoder input_kind {kind_name.lower()!r} is neither 'error' nor 'measurement'"
        )
    pw = PathwayParams(
        input_scale=float(_meta(f"{where}.encoder", encoder, "input_scale")),
        tau=_decay(
            f"{where}/readout.decay",
            _array(f"{where}/readout.tau", readout.tau, (1,), np.float64),
            _meta(f"{where}/readout", readout.metadata, "decay"),
            dt,
        )[0],
        gain=_array(f"{where}/gain.scale", sub.nodes["gain"].scale, (1,))[0],
        out_scale=_array(f"{where}/out_scale.scale", sub.nodes["out_scale"].scale, (1,))[0],
        enc_offset=_array(f"{where}.encoder.offset", _meta(f"{where}.encoder", encoder, "offset"), (n,)),
        enc_slope=_array(f"{where}.encoder.slope", _meta(f"{where}.encoder", encoder, "slope"), (n,)),
        w_in=w_in,
        decay_i=_decay(f"{where}/lif.decay_i", tau_syn, _meta(f"{where}/lif", lif.metadata, "decay_i"), dt),
        decay_v=_decay(f"{where}/lif.decay_v", tau_mem, _meta(f"{where}/lif", lif.metadata, "decay_v"), dt),
        theta0=_array(f"{where}/lif.v_threshold", lif.v_threshold, (n,)),
        thresh_add=_array(f"{where}/lif.thresh_add", _meta(where, adaptation, "thresh_add"), (n,)),
        counter_bound=_array(f"{where}/lif.counter_bound", _meta(where, adaptation, "counter_bound"), (n,)),
        w_out=_array(f"{where}/w_out.weight", sub.nodes["w_out"].weight, (1, n))[0],
    )
    return pw, {"input_kind": InputKind[kind_name], "param_set": int(_meta(where, sub.metadata, "param_set"))}


def _same_pathway(a: PathwayParams, b: PathwayParams) -> bool:
    scalars = ("input_scale", "tau", "gain", "out_scale")
    if any(np.asarray(getattr(a, s)).tobytes() != np.asarray(getattr(b, s)).tobytes() for s in scalars):
        return False
    return all(getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in ARRAY_FIELDS)


def graph_to_params(graph: nir.NIRGraph, source: str = "NIR graph") -> NetworkParams:
    """Rebuild the ``NetworkParams`` an export was made from (parameter sets no running axis uses are not in
    the graph; the remaining ones are numbered in order)."""
    meta = graph.metadata or {}
    if _text(meta.get("format", "")) != FORMAT:
        raise GraphError(
            f"{source}: not an export of this project's network (metadata format is "
            f"{_text(meta.get('format', 'missing'))!r}, expected {FORMAT!r}); import-nir reads the graphs "
            "`groundstation export --format nir` writes"
        )
    if int(meta.get("format_version", -1)) != FORMAT_VERSION:
        raise GraphError(
            f"{source}: format_version {meta.get('format_version')!r}; this version reads {FORMAT_VERSION}"
        )
    dt = float(_meta(source, meta, "dt"))
    if not (np.isfinite(dt) and dt > 0):
        raise GraphError(f"{source}: metadata dt {dt!r} is not a positive time step")
    iwta_mask = int(_meta(source, meta, "iwta_mask"))
    rng = _meta(source, meta, "rng")
    rng_name = _text(_meta(f"{source}.rng", rng, "kind")).upper()
    if rng_name not in RngKind.__members__:
        raise GraphError(f"{source}: unknown generator {rng_name.lower()!r}")
    sets: dict[int, dict[str, PathwayParams]] = {}
    axis_set: dict[int, int] = {}
    kinds: dict[int, InputKind] = {}
    for axis_index, axis in enumerate(AXES):
        present = [t for t in TERMS if f"{axis}_{t}" in graph.nodes]
        if not present:
            continue
        if len(present) != 3:
            raise GraphError(f"{source}: axis {axis} has the pathways {present}, expected p, i and d")
        pathways, set_index = {}, None
        for term_index, term in enumerate(TERMS):
            name = f"{axis}_{term}"
            sub = graph.nodes[name]
            if not isinstance(sub, nir.NIRGraph):
                raise GraphError(f"{source}: {name} is a {type(sub).__name__}, expected a pathway subgraph")
            pw, info = _pathway(f"{source}: {name}", sub, dt, bool(iwta_mask >> term_index & 1))
            if kinds.setdefault(term_index, info["input_kind"]) != info["input_kind"]:
                raise GraphError(
                    f"{source}: {name} has another input kind than the same pathway of another axis"
                )
            if set_index is not None and info["param_set"] != set_index:
                raise GraphError(f"{source}: the pathways of axis {axis} name different parameter sets")
            set_index = info["param_set"]
            pathways[term] = pw
        if set_index in sets:
            if not all(_same_pathway(sets[set_index][t], pathways[t]) for t in TERMS):
                raise GraphError(
                    f"{source}: axis {axis} claims parameter set {set_index} but its values differ"
                )
        else:
            sets[set_index] = pathways
        axis_set[axis_index] = set_index
    if not sets:
        raise GraphError(f"{source}: the graph has no pathway subgraph (roll_p, ...)")
    order = sorted(sets)
    renumber = {old: new for new, old in enumerate(order)}
    stored = np.asarray(meta.get("axis_param_set", [0, 0, 0])).astype(int).tolist()
    axis_param_set = tuple(
        renumber[axis_set[a]] if a in axis_set else renumber.get(stored[a] if a < len(stored) else 0, 0)
        for a in range(3)
    )
    model_id_hex = _text(meta.get("model_id", "00" * 16))
    try:
        model_id = bytes.fromhex(model_id_hex)
    except ValueError:
        raise GraphError(f"{source}: model_id {model_id_hex!r} is not hex") from None
    try:
        params = NetworkParams(
            param_sets=tuple(ParamSet(**sets[i]) for i in order),
            axis_param_set=axis_param_set,
            axis_mask=sum(1 << a for a in axis_set),
            iwta_mask=iwta_mask,
            input_kind=tuple(kinds[t] for t in range(3)),
            rng_kind=RngKind[rng_name],
            rng_seed=int(_meta(f"{source}.rng", rng, "seed")),
            param_decimals=int(meta.get("param_decimals", 0)),
            model_id=model_id,
        )
    except ValueError as exc:
        raise GraphError(f"{source}: the parameters do not form a valid network: {exc}") from None
    _check_finite(source, params)
    return params
