"""Runs exported pathways in snnTorch, a simulator nobody here wrote (the NIR cross-check's consumer side).

Run with the consumer venv's python (``scripts/nir_consumer_venv.sh snntorch``), not the project's: it imports
nir, nirtorch, snnTorch, torch and numpy, never this project, so it sees nothing but the NIR file::

    python consumer_snntorch.py GRAPH.nir SPIKES.npz OUT.npz

``SPIKES.npz`` holds, per pathway subgraph name (``roll_p``, ...), the encoder spike trains [T, N] uint8 fed
to the reference. For each pathway, the part snnTorch can import (``input → w_in → lif``; its importer maps
Linear and CubaLIF but not LI or Scale) goes through ``snntorch.import_nir.import_from_nir`` unchanged,
and is stepped once per time step (batch 1). Two runs per pathway:

- ``imported``: snnTorch's neurons exactly as its importer builds them (it hard-codes
  ``reset_mechanism="zero"``, NIR's reset to ``v_reset``);
- ``subtract``: the same imported neurons rebuilt with snnTorch's own reset by subtraction (same alpha,
  beta and threshold tensors), which is what the graph's ``reset = subtract`` metadata asks for.

snnTorch has no LI; the cross-check evaluates the readout from the NIR nodes. OUT.npz gets, per pathway and
run, ``<name>.<run>.hid`` (spikes [T, N] uint8), and the decays snnTorch imported (``<name>.alpha``,
``.beta``, ``.threshold``).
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


def with_subtractive_reset(snn, imported):
    return snn.Synaptic(
        alpha=imported.alpha.detach().clone(),
        beta=imported.beta.detach().clone(),
        threshold=imported.threshold.detach().clone(),
        reset_mechanism="subtract",
        init_hidden=True,
        reset_delay=False,
    )


def run_spiking(torch, net, spikes: np.ndarray) -> np.ndarray:
    trains = torch.from_numpy(spikes.astype(np.float32))
    out = np.zeros(spikes.shape, dtype=np.uint8)
    with torch.no_grad():
        for step in range(len(spikes)):
            result = net(trains[step : step + 1])
            hidden = result[0] if isinstance(result, tuple) else result
            out[step] = hidden[0].numpy() > 0.5
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    import nir
    import snntorch as snn
    import torch
    from snntorch.import_nir import import_from_nir

    graph_path, spikes_path, out_path = argv
    graph = nir.read(graph_path)
    spikes = np.load(spikes_path)
    results = {}
    for name in spikes.files:
        sub = graph.nodes[name]
        trains = spikes[name]
        for run in ("imported", "subtract"):
            net = import_from_nir(spiking_part(nir, sub))
            if run == "imported":
                results[f"{name}.alpha"] = net.lif.alpha.detach().numpy().astype(np.float32)
                results[f"{name}.beta"] = net.lif.beta.detach().numpy().astype(np.float32)
                results[f"{name}.threshold"] = net.lif.threshold.detach().numpy().astype(np.float32)
            else:
                net.lif = with_subtractive_reset(snn, net.lif)
            results[f"{name}.{run}.hid"] = run_spiking(torch, net, trains)
    np.savez_compressed(out_path, **results)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
