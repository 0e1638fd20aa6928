"""The NIR cross-check: our exported pathways run in simulators nobody here wrote, against the reference.

    python -m training.nir.crosscheck --model tinysnn:../shared/data/tinysnn/model_v2.pt \\
        --log ../shared/data/crazyflie-suite/pid_flown/log03 [--axis roll] [--steps N] [--json OUT]

1. The reference inference (``training.snn.reference``) runs the model open loop on the log (the logged
   f32 setpoints and gyro, pitch measured as −gyro.y, as ``groundstation replay`` does) and keeps its
   encoder and hidden spike trains.
2. The model is exported to NIR at each consumer's step: Spyx takes dt from its caller (2 ms, ours);
   snnTorch's importer hard-codes dt = 1e-4 s, so its graph is written at that step (the discrete network
   is the same at any dt: every τ scales with it).
3. Each consumer's runner (``consumer_spyx.py``, ``consumer_snntorch.py``) runs in its own venv
   (``scripts/nir_consumer_venv.sh``) and feeds each pathway of one axis the reference's encoder spikes
   (the encoder is stochastic and outside the graph); they return the hidden spikes.
4. Neither importer maps our readout (Spyx takes LI only inside its PSU_LIF, snnTorch has no LI, neither
   has Scale), so ``nir_readout`` evaluates it from the graph's own LI and Scale nodes under forward Euler.
5. Per pathway and run: correlation and largest difference of the term, hidden spikes that differ, and
   the cause: ``diagnostics.replay_lif`` re-runs our neurons under the consumer's rule (which must then
   reproduce the consumer's spikes exactly) and counts the events where the rules part.

The reference inference also prices two consumer conventions on the whole network: an exact-exponential
consumer (``diagnostics.zoh_params``) and one that ignores IWTA (``diagnostics.without_iwta``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import nir
import numpy as np

from neurocf_common.errors import UserFacingError
from neurocf_common.paths import REPO_ROOT
from training.nir import diagnostics
from training.nir.export import export_nir, pathway_name
from training.nir.importer import import_nir
from training.nir.mapping import DT_S
from training.snn import iwta_ref
from training.snn.blob import write_blob
from training.snn.params import AXES, TERMS, NetworkParams
from training.snn.reference import ReferenceNetwork

F32 = np.float32

VENV_SCRIPT = REPO_ROOT / "scripts" / "nir_consumer_venv.sh"


@dataclass(frozen=True)
class Consumer:
    name: str
    label: str
    runner: Path
    dt: float  # the step its graph is written at
    runs: dict[str, str]  # consumer run -> the diagnostics.replay_lif rule that reproduces it


CONSUMERS = {
    "spyx": Consumer(
        "spyx",
        "Spyx 1.0.0 spyx.nir.from_nir (JAX 0.10.2, nir 1.0.8), dt = 2 ms",
        Path(__file__).with_name("consumer_spyx.py"),
        DT_S,
        {"imported": "strict_fma"},
    ),
    "snntorch": Consumer(
        "snntorch",
        "snnTorch 1.0.0 import_from_nir (nirtorch 2.6, nir 1.0.8), dt = 1e-4 s (its fixed step)",
        Path(__file__).with_name("consumer_snntorch.py"),
        1e-4,
        {"imported": "zero", "subtract": "snntorch_subtract"},
    ),
}


class ConsumerUnavailable(UserFacingError):
    """The consumer simulator's environment cannot be built or run here."""


def consumer_python(consumer: str) -> str:
    """The consumer venv's python, building the venv if needed (``scripts/nir_consumer_venv.sh``)."""
    command = ["bash", str(VENV_SCRIPT), consumer]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=1200)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ConsumerUnavailable(f"{VENV_SCRIPT}: could not run ({exc})") from None
    lines = result.stdout.strip().splitlines()
    if result.returncode != 0 or not lines:
        reason = result.stderr.strip().splitlines()[-1:] or ["no output"]
        raise ConsumerUnavailable(f"{VENV_SCRIPT}: the {consumer} venv is not available: {reason[0]}")
    return lines[-1]


def nir_readout(sub, hidden: np.ndarray, dt: float) -> np.ndarray:
    """A pathway's term from hidden spikes [T, N], by the graph's nodes: ``acc = W_out·s``, NIR's LI
    ``τ dy/dt = v_leak − y + r·acc`` under forward Euler at ``dt``, then the two Scales (f32)."""
    li = sub.nodes["readout"]
    w_out = np.asarray(sub.nodes["w_out"].weight, dtype=F32)
    step_over_tau = (F32(dt) / np.asarray(li.tau, dtype=F32)).astype(F32)
    r, v_leak = np.asarray(li.r, dtype=F32), np.asarray(li.v_leak, dtype=F32)
    gain, out_scale = (np.asarray(sub.nodes[k].scale, dtype=F32) for k in ("gain", "out_scale"))
    acc = (hidden.astype(F32) @ w_out.T).astype(F32)
    y = np.zeros(1, F32)
    terms = np.zeros(len(hidden), F32)
    for step in range(len(hidden)):
        y = (y + step_over_tau * (v_leak - y + r * acc[step])).astype(F32)
        terms[step] = ((y * gain).astype(F32) * out_scale).astype(F32)[0]
    return terms


@dataclass
class PathwayCheck:
    name: str
    runs: dict[str, dict] = field(default_factory=dict)
    decays_equal: bool = False


@dataclass
class ConsumerCheck:
    consumer: Consumer
    round_trip_exact: bool
    pathways: list[PathwayCheck]


@dataclass
class CrossCheck:
    model: str
    log: str
    steps: int
    axis: str
    consumers: list[ConsumerCheck]
    notes: dict
    costs: dict

    def as_dict(self) -> dict:
        return {
            "model": self.model,
            "log": self.log,
            "steps": self.steps,
            "axis": self.axis,
            "consumers": [
                {
                    "consumer": c.consumer.label,
                    "graph_dt": c.consumer.dt,
                    "round_trip_exact": c.round_trip_exact,
                    "pathways": [
                        {"name": p.name, "decays_equal": p.decays_equal, "runs": p.runs} for p in c.pathways
                    ],
                }
                for c in self.consumers
            ],
            "reference_events": self.notes,
            "costs": self.costs,
        }


def _currents(pw, enc: np.ndarray, iwta: bool) -> np.ndarray:
    if iwta:
        q = iwta_ref.partner_index(pw.n_units)
        return iwta_ref.iwta_current(enc, enc[:, q], pw.w_in)
    return iwta_ref.plain_current(enc, pw.w_in)


def _spike_stats(reference: np.ndarray, other: np.ndarray) -> dict:
    differ = reference != other
    rows = np.flatnonzero(differ.any(axis=1))
    return {
        "hidden_spikes_differing": int(differ.sum()),
        "hidden_spikes_reference": int(reference.sum()),
        "first_differing_step": int(rows[0]) if len(rows) else -1,
    }


def reference_events(params: NetworkParams, trace, axis: int) -> dict:
    """Per pathway of ``axis``: the events where the threshold and reset conventions part, counted on our
    own neurons (for IWTA pathways on the plain LIF a consumer without adaptation runs)."""
    notes = {}
    pset = params.for_axis(axis)
    for k, term in enumerate(TERMS):
        pw = pset.pathway(term)
        iwta = bool(params.iwta_mask >> k & 1)
        current = _currents(pw, trace.spikes("enc", axis, k), iwta)
        ours = diagnostics.replay_lif(current, pw.decay_i, pw.decay_v, pw.theta0, "ours")
        strict = diagnostics.replay_lif(current, pw.decay_i, pw.decay_v, pw.theta0, "strict")
        note = {
            "iwta": iwta,
            "equal_events": int(ours["equal"].sum()),
            "over_threshold_after_reset": int(ours["over"].sum()),
            "strict_vs_ours_spikes_differing": int((strict["spikes"] != ours["spikes"]).sum()),
        }
        if iwta:
            ref_hid = trace.spikes("hid", axis, k)
            note["plain_lif_vs_reference_spikes_differing"] = int((ours["spikes"] != ref_hid).sum())
        notes[pathway_name(axis, k)] = note
    return notes


def check_consumer(
    consumer: Consumer, graph, params: NetworkParams, trace, consumer_out: dict, axis: int, references: dict
) -> list[PathwayCheck]:
    """``graph``: the file the consumer read; ``references``: label -> terms [T, 3, 3] (the reference,
    and the reference without IWTA)."""
    checks = []
    pset = params.for_axis(axis)
    for k, term in enumerate(TERMS):
        name = pathway_name(axis, k)
        pw = pset.pathway(term)
        iwta = bool(params.iwta_mask >> k & 1)
        ref_hid = trace.spikes("hid", axis, k)
        current = _currents(pw, trace.spikes("enc", axis, k), iwta)
        check = PathwayCheck(name)
        check.decays_equal = bool(  # a consumer may keep a decay shared by all neurons as one scalar
            np.array_equal(np.broadcast_to(consumer_out[f"{name}.alpha"], pw.decay_i.shape), pw.decay_i)
            and np.array_equal(np.broadcast_to(consumer_out[f"{name}.beta"], pw.decay_v.shape), pw.decay_v)
        )
        for run, rule in consumer.runs.items():
            hid = consumer_out[f"{name}.{run}.hid"].astype(bool)
            term_trace = nir_readout(graph.nodes[name], hid, consumer.dt)
            stats = {
                label: diagnostics.compare(ref[:, axis, k], term_trace) for label, ref in references.items()
            }
            if not iwta:
                stats.pop("reference_without_iwta", None)
            stats.update(_spike_stats(ref_hid, hid))
            replay = diagnostics.replay_lif(current, pw.decay_i, pw.decay_v, pw.theta0, rule)
            stats["rule"] = rule
            stats["rule_replay_vs_consumer_spikes_differing"] = int((replay["spikes"] != hid).sum())
            check.runs[run] = stats
        checks.append(check)
    return checks


def network_costs(
    params: NetworkParams, setpoint, measured, reference_terms: np.ndarray
) -> tuple[dict, dict]:
    """The consumer-convention variants run by the reference inference, compared with the reference per
    active pathway; also returns their term traces."""
    variants = {
        "exact_exponential": diagnostics.zoh_params(params),
        "iwta_ignored": diagnostics.without_iwta(params),
    }
    out, traces = {}, {}
    for label, variant in variants.items():
        traces[label] = terms = ReferenceNetwork(variant).run(setpoint, measured).terms
        out[label] = {
            pathway_name(a, k): diagnostics.compare(reference_terms[:, a, k], terms[:, a, k])
            for a in params.active_axes()
            for k in range(3)
        }
    return out, traces


def _run_consumer(consumer: Consumer, python: str, params: NetworkParams, spikes: dict):
    """-> (export -> import bit-exact, the consumer's outputs, the graph as read back from its file)."""
    with tempfile.TemporaryDirectory(prefix=f"nir-crosscheck-{consumer.name}-") as tmp:
        graph_path, spikes_path, out_path = (Path(tmp) / n for n in ("graph.nir", "spikes.npz", "out.npz"))
        export_nir(params, graph_path, dt=consumer.dt)
        round_trip_exact = write_blob(import_nir(graph_path)) == write_blob(params)
        graph = nir.read(graph_path)
        np.savez(spikes_path, **spikes)
        result = subprocess.run(
            [python, str(consumer.runner), str(graph_path), str(spikes_path), str(out_path)],
            capture_output=True,
            text=True,
            timeout=3600,
        )
        if result.returncode != 0:
            tail = "\n".join(result.stderr.strip().splitlines()[-5:])
            raise ConsumerUnavailable(f"the {consumer.name} runner failed:\n{tail}")
        with np.load(out_path) as data:
            return round_trip_exact, {k: data[k] for k in data.files}, graph


def run_crosscheck(
    model_spec: str,
    log: str | Path,
    axis: str = "roll",
    steps: int | None = None,
    consumers: dict[str, str | None] | None = None,
) -> CrossCheck:
    """``consumers``: consumer name -> its python (None: build its venv); default both, built."""
    from training.models import resolve_model
    from training.replay import load_replay_inputs

    model = resolve_model(model_spec)
    if model.params is None:
        raise UserFacingError(f"{model_spec}: a PID has no network to cross-check")
    params = model.params
    if axis not in AXES or not params.axis_mask >> AXES.index(axis) & 1:
        raise UserFacingError(f"--axis {axis}: the model runs {[AXES[a] for a in params.active_axes()]}")
    axis_index = AXES.index(axis)
    inputs = load_replay_inputs(log)
    setpoint, measured = inputs.setpoint, inputs.measured
    if steps is not None:
        setpoint, measured = setpoint[:steps], measured[:steps]
    if len(setpoint) < 2:
        raise UserFacingError(f"{log}: fewer than 2 steps to compare")
    trace = ReferenceNetwork(params).run(setpoint, measured, keep_spikes=True)
    costs, variant_terms = network_costs(params, setpoint, measured, trace.terms)
    references = {"reference": trace.terms, "reference_without_iwta": variant_terms["iwta_ignored"]}
    spikes = {
        pathway_name(axis_index, k): trace.spikes("enc", axis_index, k).astype(np.uint8) for k in range(3)
    }
    checks = []
    for name, python in (consumers or {n: None for n in CONSUMERS}).items():
        consumer = CONSUMERS[name]
        round_trip_exact, out, graph = _run_consumer(
            consumer, python or consumer_python(name), params, spikes
        )
        pathways = check_consumer(consumer, graph, params, trace, out, axis_index, references)
        checks.append(ConsumerCheck(consumer, round_trip_exact, pathways))
    return CrossCheck(
        model=model.name,
        log=str(log),
        steps=len(setpoint),
        axis=axis,
        consumers=checks,
        notes=reference_events(params, trace, axis_index),
        costs=costs,
    )


def format_report(check: CrossCheck) -> str:
    lines = [f"NIR cross-check: {check.model} on {check.log} ({check.steps} steps), axis {check.axis}", ""]
    for c in check.consumers:
        lines += [
            f"consumer: {c.consumer.label}; export -> import round trip bit-exact: {c.round_trip_exact}",
            f"  {'pathway':8} {'run':9} {'corr':>9} {'max|diff|':>10} {'max|ref|':>9} {'spikes differ':>16} "
            f"{'first':>6}  replay of our neurons with the consumer's rule",
        ]
        for p in c.pathways:
            for run, s in p.runs.items():
                ref = s["reference"]
                share = s["hidden_spikes_differing"] / max(1, s["hidden_spikes_reference"])
                lines.append(
                    f"  {p.name:8} {run:9} {ref['corr']:9.6f} {ref['max_abs_diff']:10.3f} "
                    f"{ref['max_abs_ref']:9.1f} {s['hidden_spikes_differing']:8d} ({share:5.1%}) "
                    f"{s['first_differing_step']:6d}  {s['rule']}: differs from the consumer in "
                    f"{s['rule_replay_vs_consumer_spikes_differing']} spikes"
                )
                if "reference_without_iwta" in s:
                    w = s["reference_without_iwta"]
                    lines.append(
                        f"  {'':8} {'':9} vs the reference without IWTA: corr {w['corr']:.6f}, "
                        f"max|diff| {w['max_abs_diff']:.3f}"
                    )
            lines.append(f"  {'':8} decays imported bit-equal to ours: {p.decays_equal}")
        lines.append("")
    lines.append("events in our own neurons where the conventions part (whole run):")
    for name, n in check.notes.items():
        extra = (
            "; plain LIF (IWTA ignored) differs from the reference in "
            f"{n['plain_lif_vs_reference_spikes_differing']} spikes"
            if n["iwta"]
            else ""
        )
        lines.append(
            f"  {name}: u == θ exactly {n['equal_events']} times (strict > changes "
            f"{n['strict_vs_ours_spikes_differing']} spikes); v ≥ θ after a reset "
            f"{n['over_threshold_after_reset']} times{extra}"
        )
    lines += ["", "what a consumer convention costs on the whole network (reference inference):"]
    for label, per in check.costs.items():
        cells = ", ".join(
            f"{name} corr {s['corr']:.4f} max {s['max_abs_diff']:.1f}" for name, s in per.items()
        )
        lines.append(f"  {label}: {cells}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m training.nir.crosscheck", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--model", required=True, help="model directory, .snnw blob or 'tinysnn:PATH'")
    parser.add_argument("--log", required=True, type=Path, help="flight log (usdlog or dataset directory)")
    parser.add_argument("--axis", default="roll", choices=AXES)
    parser.add_argument("--steps", type=int, default=None, help="only the first N steps")
    parser.add_argument(
        "--consumer", action="append", choices=sorted(CONSUMERS), help="run only this consumer (repeatable)"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    args = parser.parse_args(argv)
    try:
        wanted = {name: None for name in (args.consumer or CONSUMERS)}
        check = run_crosscheck(args.model, args.log, args.axis, args.steps, wanted)
    except UserFacingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_report(check))
    if args.json is not None:
        args.json.write_text(json.dumps(check.as_dict(), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
