"""Our network as a NIR graph (``docs/nir.md``): ``build_graph`` and ``export_nir``.

One pathway subgraph per active axis and term, named ``<axis>_<term>`` (``roll_p``, ``roll_i``, …), each the
chain::

    input (Input [N]: encoder spikes e_j)
      → w_in (Linear [N, N]: diagonal w_j; IWTA pathways also w_j at (j, partner(j)))
      → lif (CubaLIF [N]: τ_syn, τ_mem, r, w_in from the decays, v_threshold = θ0)
      → w_out (Linear [1, N])
      → readout (LI [1]: τ from the readout leak, r = 1)
      → gain (Scale [1]: g) → out_scale (Scale [1]: O)
      → output (Output [1]: the term, rate-PID command units)

and at the top level one ``Input`` (``<axis>_<term>_spikes``) and one ``Output`` (``<axis>_<term>_term``)
per pathway. Continuous parameters follow ``mapping`` at the graph's ``dt``. What NIR cannot express is in
metadata: the encoder (graph inputs are its spike trains), the soft reset and ``v ≥ θ``, the threshold
adaptation of IWTA pathways, the generator and the settings needed to rebuild ``NetworkParams`` exactly.

Why pathways and not one subgraph per axis: nir 1.0.8's type inference wraps each root subgraph of a
graph in a single ``Input`` (``NIRGraph.infer_types``), so a nested graph with three inputs makes
``nir.read`` fail; single-input pathway subgraphs load, and are what NIR importers can run on their own.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import nir
import numpy as np

from training.models import write_bytes_atomic
from training.nir import mapping
from training.snn.iwta_ref import partner_index
from training.snn.params import AXES, TERMS, InputKind, NetworkParams, PathwayParams, RngKind

F32 = np.float32
FORMAT = "neuro-crazyflie-snn"
FORMAT_VERSION = 1
PATHWAY_NODES = ("input", "w_in", "lif", "w_out", "readout", "gain", "out_scale", "output")
ROLES = {"p": "proportional", "i": "integral", "d": "derivative"}

ENCODER_RULE = (
    "u = f32(r - m) (input_kind error) or u = m (measurement), m the measured rate with pitch = -gyro.y; "
    "x = f32(f64(u) * input_scale); e_j = 1 if f32(f32(slope_j * x) + offset_j) > U_j else 0, one uniform "
    "U_j in [0, 1] per unit and step: P(e_j = 1) = clip(slope_j * x + offset_j, 0, 1)"
)
NEURON_RULE = (
    "per step: c = f32(f32(c * decay_i) + I); v = f32(f32(v * decay_v) + c) (current first, the voltage "
    "uses the new current); spike if v >= theta (non-strict); then v = f32(v - theta) (reset by "
    "subtraction, at most one spike per step, no refractory period, resting potential 0)"
)
IWTA_RULE = (
    "q = partner(j) = j xor 1; counter t_j = f32(f32(t_j - e_j) + e_q), clamped to [-B_j, B_j] (lower "
    "bound first); theta_j = f32(theta0_j + f32(k_j * t_j)) with k = thresh_add, B = counter_bound; the "
    "counters move before the neurons update, every step; reset: t = 0"
)
READOUT_RULE = (
    "acc = sum_j w_out_j * s_j summed sequentially in f32; y = f32(f32(y * tau) + f32(acc * f32(1 - tau))); "
    "term = f32(f32(y * gain) * out_scale)"
)
CONVENTIONS = (
    "Discrete network, one step per dt seconds; the continuous parameters use the forward-Euler "
    "correspondence tau = dt / (1 - decay), r = tau_mem / dt, w_in = tau_syn / dt (Euler input gain 1); "
    "CubaLIF v_reset = 0 is the resting potential, the reset is by subtraction of the threshold "
    "(metadata reset = subtract) and the comparison is v >= threshold; IWTA pathways adapt their "
    "thresholds (lif metadata threshold_adaptation); graph inputs are encoder spike trains, the encoder "
    "is in each pathway's metadata. Full definition: docs/network.md and docs/nir.md."
)


def pathway_name(axis: int, term: int) -> str:
    return f"{AXES[axis]}_{TERMS[term]}"


def input_weights(w_in: np.ndarray, iwta: bool) -> np.ndarray:
    """The [N, N] f32 matrix with ``I = W·e``: ``W[j, j] = w_j`` and, for IWTA, ``W[j, q] = w_j`` too."""
    n = len(w_in)
    weight = np.zeros((n, n), dtype=F32)
    rows = np.arange(n)
    weight[rows, rows] = w_in
    if iwta:
        weight[rows, partner_index(n)] = w_in
    return weight


def _neuron(pw: PathwayParams, iwta: bool, dt: float) -> nir.CubaLIF:
    tau_syn = mapping.tau_from_decay(pw.decay_i, dt)
    tau_mem = mapping.tau_from_decay(pw.decay_v, dt)
    n = pw.n_units
    adaptation = {
        "active": bool(iwta),
        "thresh_add": pw.thresh_add.copy(),
        "counter_bound": pw.counter_bound.copy(),
        "partner": partner_index(n).astype(np.int32),
        "equations": IWTA_RULE,
    }
    return nir.CubaLIF(
        tau_syn=tau_syn,
        tau_mem=tau_mem,
        r=mapping.unit_gain(tau_mem, dt),
        v_leak=np.zeros(n, dtype=F32),
        v_threshold=pw.theta0.copy(),
        v_reset=np.zeros(n, dtype=F32),
        w_in=mapping.unit_gain(tau_syn, dt),
        metadata={
            "threshold_comparison": ">=",
            "reset": "subtract",
            "max_spikes_per_step": 1,
            "equations": NEURON_RULE,
            "threshold_adaptation": adaptation,
            # the deployed f32 decays: tau holds them to f64 precision only, which loses bits below ~1e-8
            "decay_i": pw.decay_i.copy(),
            "decay_v": pw.decay_v.copy(),
        },
    )


def pathway_graph(
    pw: PathwayParams, axis: int, term: int, param_set: int, input_kind: InputKind, iwta: bool, dt: float
) -> nir.NIRGraph:
    """One pathway as a single-input, single-output NIR graph (the chain in the module docstring)."""
    n = pw.n_units
    tau_readout = mapping.tau_from_decay(np.array([pw.tau]), dt)
    nodes = {
        "input": nir.Input(np.array([n])),
        "w_in": nir.Linear(input_weights(pw.w_in, iwta)),
        "lif": _neuron(pw, iwta, dt),
        "w_out": nir.Linear(pw.w_out.reshape(1, n).copy()),
        "readout": nir.LI(
            tau=tau_readout,
            r=np.ones(1, dtype=np.float64),
            v_leak=np.zeros(1, dtype=np.float64),
            metadata={"equations": READOUT_RULE, "decay": np.array([pw.tau], dtype=F32)},
        ),
        "gain": nir.Scale(np.array([pw.gain], dtype=F32)),
        "out_scale": nir.Scale(np.array([pw.out_scale], dtype=F32)),
        "output": nir.Output(np.array([1])),
    }
    edges = list(zip(PATHWAY_NODES[:-1], PATHWAY_NODES[1:], strict=True))
    metadata = {
        "axis": AXES[axis],
        "term": TERMS[term],
        "role": ROLES[TERMS[term]],
        "param_set": int(param_set),
        "input_signal": "encoder spikes e_j (0 or 1), unit j drives neuron j",
        "output_unit": "rate-PID command units",
        "encoder": {
            "input_kind": InputKind(input_kind).name.lower(),
            "input_scale": float(pw.input_scale),
            "offset": pw.enc_offset.copy(),
            "slope": pw.enc_slope.copy(),
            "rule": ENCODER_RULE,
        },
    }
    if TERMS[term] == "d":
        metadata["readout_note"] = (
            "derivative: one population; a band-pass 'fast - slow' readout when the output weights of the "
            "slower-decaying neurons carry the opposite sign (the authors' network: neurons 0-79 fast, "
            "80-159 slow)"
        )
    return nir.NIRGraph(nodes=nodes, edges=edges, metadata=metadata)


def build_graph(params: NetworkParams, dt: float = mapping.DT_S) -> nir.NIRGraph:
    """The whole network (active axes only) as one NIR graph; ``dt`` is the step the graph is written for."""
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    nodes, edges, names = {}, [], []
    for axis in params.active_axes():
        pset = params.for_axis(axis)
        for term_index, term in enumerate(TERMS):
            name = pathway_name(axis, term_index)
            names.append(name)
            pw = pset.pathway(term)
            iwta = bool(params.iwta_mask >> term_index & 1)
            nodes[f"{name}_spikes"] = nir.Input(np.array([pw.n_units]))
            nodes[name] = pathway_graph(
                pw, axis, term_index, params.axis_param_set[axis], params.input_kind[term_index], iwta, dt
            )
            nodes[f"{name}_term"] = nir.Output(np.array([1]))
            edges += [(f"{name}_spikes", name), (name, f"{name}_term")]
    metadata = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "dt": float(dt),
        "mapping": "forward_euler",
        "conventions": CONVENTIONS,
        "pathways": ",".join(names),
        "axes": ",".join(AXES[a] for a in params.active_axes()),
        "axis_param_set": np.asarray(params.axis_param_set, dtype=np.int64),
        "n_param_sets": len(params.param_sets),
        "iwta_mask": int(params.iwta_mask),
        "rng": {
            "kind": RngKind(params.rng_kind).name.lower(),
            "seed": int(params.rng_seed),
            "draw_order": "active axes roll, pitch, yaw; within an axis P, I, D; in a pathway unit 0..N-1",
        },
        "param_decimals": int(params.param_decimals),
        "model_id": params.model_id.hex(),
    }
    return nir.NIRGraph(nodes=nodes, edges=edges, metadata=metadata)


def graph_digest(graph: nir.NIRGraph) -> str:
    """sha256 of the graph's content (nodes, edges, metadata; arrays by dtype, shape and bytes), so two graphs
    compare equal whether built in memory or read back from a file (the HDF5 bytes themselves differ)."""
    digest = hashlib.sha256()

    def feed(value) -> None:
        if isinstance(value, dict):
            digest.update(b"{")
            for key in sorted(value):
                feed(str(key))
                feed(value[key])
            digest.update(b"}")
        elif isinstance(value, (list, tuple)):
            digest.update(b"[")
            for item in value:
                feed(item)
            digest.update(b"]")
        elif isinstance(value, np.ndarray) and value.dtype.kind not in "OSU":
            digest.update(f"a{value.dtype.str}{value.shape}".encode() + np.ascontiguousarray(value).tobytes())
        elif isinstance(value, (bytes, str)):
            digest.update(b"s" + (value if isinstance(value, bytes) else value.encode()))
        elif isinstance(value, (np.generic, int, float, bool)):
            item = value.item() if isinstance(value, np.generic) else value
            digest.update(f"n{item!r}".encode())
        else:
            raise TypeError(f"cannot digest a {type(value).__name__}")

    feed(graph.to_dict())
    return digest.hexdigest()


def graph_bytes(graph: nir.NIRGraph) -> bytes:
    """The HDF5 file ``nir.write`` makes of ``graph``."""
    buffer = io.BytesIO()
    nir.write(buffer, graph)
    return buffer.getvalue()


def export_nir(params: NetworkParams, path: str | Path, dt: float = mapping.DT_S) -> nir.NIRGraph:
    """Write ``params`` as a NIR file (through a temporary file and a rename); returns the graph."""
    graph = build_graph(params, dt)
    write_bytes_atomic(path, graph_bytes(graph))
    return graph
