"""Figures of the experiments (matplotlib, Agg backend: no display needed).

Each function takes the traces or results its experiment returns and writes one PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LABELS = {"pd": "PD", "recurrent": "PD + recurrent I", "iwta": "PD + IWTA I"}
COLOURS = {"pd": "tab:orange", "recurrent": "tab:green", "iwta": "tab:blue"}


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise FileNotFoundError(f"cannot write the plot {path}: the directory {path.parent} does not exist")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_integrator(traces: dict, summary: dict, path: str | Path, references: dict | None = None) -> Path:
    """Position of the double integrator under each controller (run mean bold, single runs faint), and
    the conventional controllers' responses (``references``: time_s plus one position per name) dotted."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, position in (references or {}).items():
        if name != "time_s":
            ax.plot(references["time_s"], position, ":", color="gray", linewidth=1.0, label=name)
    for kind, trace in traces.items():
        t, y = trace["time_s"], trace["position"]
        ax.plot(t, y, color=COLOURS[kind], alpha=0.15, linewidth=0.6)
        e_ss = summary[kind]["e_ss"]
        ax.plot(
            t, y.mean(axis=1), color=COLOURS[kind], linewidth=1.8, label=f"{LABELS[kind]} (e_ss {e_ss:+.4f})"
        )
    ax.axhline(0.0, color="black", linestyle="--", linewidth=0.8, label="setpoint")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position y")
    ax.set_title("Double integrator, x0 = [0.3, 0], disturbance g = 4")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_derivative(result: dict, path: str | Path) -> Path:
    """Normalised MSE and 1 − ρ against frequency per training band (shaded), with three responses of the
    5–7 Hz model: below, inside and above its band."""
    sweeps = dict(result["bands"]) | dict(result.get("broadband", {}))
    fig = plt.figure(figsize=(11, 7))
    grid = fig.add_gridspec(2, 3, height_ratios=[1.3, 1])
    styles = {
        "5-7": ("tab:red", "-"),
        "2-10": ("tab:blue", "-"),
        "2-10-spread": ("tab:purple", "--"),
        "2-10-dctied": ("tab:green", "--"),
        "2-10-spread-dctied": ("tab:olive", ":"),
    }
    for col, (metric, label) in enumerate(
        (("mse", "normalised MSE"), ("pearson_loss", "Pearson loss 1 − ρ"))
    ):
        ax = fig.add_subplot(grid[0, col])
        for name, sweep in sweeps.items():
            colour, style = styles.get(name, ("gray", ":"))
            ax.plot(
                sweep["freq_hz"], sweep[metric], style, marker="o", markersize=3, color=colour, label=name
            )
        for name in ("5-7", "2-10"):
            if name in result["bands"]:
                lo, hi = result["bands"][name]["band_hz"]
                ax.axvspan(lo, hi, color=styles[name][0], alpha=0.1)
        ax.set_yscale("log")
        ax.set_xlabel("input frequency (Hz)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(title="trained on (Hz)")
    ax_text = fig.add_subplot(grid[0, 2])
    ax_text.axis("off")
    ax_text.text(
        0.0,
        0.5,
        "D pathway trained on sines in a band\n(shaded), evaluated from 1 to 15 Hz.\n"
        "Below: the 5-7 Hz model's response\n(blue) and the true derivative (black).",
        va="center",
    )
    if "5-7" in result["bands"]:
        sweep = result["bands"]["5-7"]
        freqs = np.asarray(sweep["freq_hz"])
        for col, want in enumerate((2.0, 6.0, 12.0)):
            k = int(np.argmin(np.abs(freqs - want)))
            response = sweep["responses"][k]
            ax = fig.add_subplot(grid[1, col])
            t = np.arange(len(response["target"])) / 500.0
            ax.plot(t, response["target"], color="black", linewidth=1.2, label="k_d·de/dt")
            ax.plot(t, response["prediction"], color="tab:blue", linewidth=0.8, label="D term")
            where = "below" if freqs[k] < 5 else "inside" if freqs[k] <= 7 else "above"
            ax.set_title(f"{freqs[k]:g} Hz ({where} the band)")
            ax.set_xlabel("time (s)")
            ax.set_xlim(0, min(t[-1], 3.0 / freqs[k]))
            if col == 0:
                ax.set_ylabel("command units")
                ax.legend(loc="lower left", fontsize=8)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_windup(metrics: dict, traces: dict, path: str | Path) -> Path:
    """I term of each model, in units of the PID's ki·iLimit, on the saturating input."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    t = np.asarray(traces["time_s"])
    limit = metrics["pid_limit"]
    colours = {"pid": "black", "snn_tied": "tab:blue", "tinysnn": "tab:red"}
    for name, colour in colours.items():
        if name in traces:
            ratio = metrics[name]["plateau_ratio"]
            ax.plot(t, np.asarray(traces[name]) / limit, color=colour, label=f"{name} (plateau {ratio:.2f}×)")
    ax2 = ax.twinx()
    ax2.plot(t, traces["error"], color="gray", linestyle=":", label="error (deg/s)")
    ax2.set_ylabel("roll rate error (deg/s)")
    ax.axhline(1.0, color="gray", linewidth=0.6)
    ax.axhline(-1.0, color="gray", linewidth=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("I term / (ki·iLimit)")
    ax.set_title("Windup: saturating input, then the sign flips")
    ax.legend(loc="lower left")
    ax.grid(alpha=0.3)
    return _save(fig, path)
