"""Runs exported pathways in Spyx (JAX), a simulator nobody here wrote: the NIR cross-check's main consumer.

Run with the Spyx consumer venv's python (``scripts/nir_consumer_venv.sh spyx``), not the project's: it
imports only nir, spyx, jax and numpy, never this project, so it sees nothing but the NIR file::

    python consumer_spyx.py GRAPH.nir SPIKES.npz OUT.npz

``SPIKES.npz`` holds, per pathway subgraph name (``roll_p``, ...), the encoder spike trains [T, N] uint8 fed
to the reference. For each pathway the part Spyx can import (``input → w_in → lif``: its importer maps
Linear and CubaLIF; it takes LI only as half of its own PSU_LIF, and has no Scale) goes through
``spyx.nir.from_nir`` unchanged, at the graph's own dt, batch 1.

Spyx's CuBaLIF emits at step n the spike of the voltage integrated at step n − 1 (it tests and resets
before integrating), so its output lags by one step: the runner appends one silent input step and drops
the first output row, which lines step n up with our step n without changing any value. OUT.npz gets
``<name>.imported.hid`` ([T, N] uint8) and the decays Spyx imported (``<name>.alpha``, ``.beta``,
``.threshold``, f32).
"""

from __future__ import annotations

import sys

import numpy as np


def spiking_part(nir, sub):
    n = int(np.asarray(sub.nodes["lif"].v_threshold).shape[0])
    nodes = {
        "input": sub.nodes["input"],
        "w_in": sub.nodes["w_in"],
        "lif": sub.nodes["lif"],
        "output": nir.Output(np.array([n])),
    }
    return nir.NIRGraph(nodes=nodes, edges=[("input", "w_in"), ("w_in", "lif"), ("lif", "output")])


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    import jax.numpy as jnp
    import nir
    from spyx.nir import from_nir

    graph_path, spikes_path, out_path = argv
    graph = nir.read(graph_path)
    dt = float(graph.metadata["dt"])
    spikes = np.load(spikes_path)
    results = {}
    for name in spikes.files:
        trains = spikes[name].astype(np.float32)
        padded = np.concatenate([trains, np.zeros((1, trains.shape[1]), np.float32)])  # one silent step
        model, out = from_nir(spiking_part(nir, graph.nodes[name]), jnp.asarray(padded)[:, None, :], dt=dt)
        results[f"{name}.imported.hid"] = (np.asarray(out)[1:, 0, :] > 0.5).astype(np.uint8)
        neuron = next(layer for layer in model.layers if type(layer).__name__ == "CuBaLIF")
        results[f"{name}.alpha"] = np.asarray(neuron.alpha[...], dtype=np.float32)
        results[f"{name}.beta"] = np.asarray(neuron.beta[...], dtype=np.float32)
        results[f"{name}.threshold"] = np.asarray(neuron.threshold, dtype=np.float32)
    np.savez_compressed(out_path, **results)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
