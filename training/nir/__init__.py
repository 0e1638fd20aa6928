"""The network in the Neuromorphic Intermediate Representation (NIR 1.0.x), ``docs/nir.md``.

- ``export_nir(params, path)`` / ``build_graph(params)``: one NIR graph per network (``export``);
- ``import_nir(path)`` / ``graph_to_params(graph)``: our exports back to ``NetworkParams`` (``importer``);
- ``mapping``: the discrete-step ↔ continuous-time parameter correspondence;
- ``diagnostics`` and ``crosscheck``: the comparison with a second simulator (snnTorch).
"""

from training.nir.export import build_graph, export_nir
from training.nir.importer import GraphError, graph_to_params, import_nir

__all__ = ["GraphError", "build_graph", "export_nir", "graph_to_params", "import_nir"]
