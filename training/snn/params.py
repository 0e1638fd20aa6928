"""The deployed parameters of the network: plain numpy float32 arrays, one definition shared by the
reference inference, the weight blob, the torch modules (which export into it) and the tinysnn import.

The semantics of every field are in ``docs/network.md``; the byte layout in ``docs/weights-format.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

AXES = ("roll", "pitch", "yaw")
TERMS = ("p", "i", "d")


class RngKind(IntEnum):
    MT19937 = 0  # the authors' generator: one sequential stream
    CTRHASH32 = 1  # counter-based, any draw computable on its own
    CTRHASH32S = 2  # this project's default: ctrhash32, one draw per pathway spread over its pairs


class InputKind(IntEnum):
    ERROR = 0  # u = setpoint − measured
    MEASUREMENT = 1  # u = measured


ARRAY_FIELDS = (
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


@dataclass(frozen=True)
class PathwayParams:
    """One pathway (P, I or D) of one parameter set; every array has length ``n_units``."""

    input_scale: float  # f64
    tau: np.float32
    gain: np.float32
    out_scale: np.float32
    enc_offset: np.ndarray
    enc_slope: np.ndarray
    w_in: np.ndarray
    decay_i: np.ndarray
    decay_v: np.ndarray
    theta0: np.ndarray
    thresh_add: np.ndarray
    counter_bound: np.ndarray
    w_out: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.w_in)
        object.__setattr__(self, "input_scale", float(self.input_scale))
        for name in ("tau", "gain", "out_scale"):
            object.__setattr__(self, name, np.float32(getattr(self, name)))
        for name in ARRAY_FIELDS:
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float32)
            if arr.shape != (n,):
                raise ValueError(f"{name} has shape {arr.shape}, expected ({n},)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if n < 2 or n % 2:
            raise ValueError(f"a pathway needs an even number of units >= 2, got {n}")

    @property
    def n_units(self) -> int:
        return len(self.w_in)


@dataclass(frozen=True)
class ParamSet:
    """The three pathways of one axis' network."""

    p: PathwayParams
    i: PathwayParams
    d: PathwayParams

    def pathway(self, term: str) -> PathwayParams:
        return getattr(self, term)


@dataclass(frozen=True)
class NetworkParams:
    """Everything the deck needs to run the network: settings plus one or more parameter sets."""

    param_sets: tuple[ParamSet, ...]
    axis_param_set: tuple[int, int, int] = (0, 1, 2)
    axis_mask: int = 0b111
    iwta_mask: int = 0b010
    input_kind: tuple[InputKind, InputKind, InputKind] = (InputKind.ERROR, InputKind.ERROR, InputKind.ERROR)
    rng_kind: RngKind = RngKind.CTRHASH32
    rng_seed: int = 1
    param_decimals: int = 0
    model_id: bytes = field(default=bytes(16))

    def __post_init__(self) -> None:
        if not 1 <= len(self.param_sets) <= 3:
            raise ValueError("between 1 and 3 parameter sets are allowed")
        if not 1 <= self.axis_mask <= 7:
            raise ValueError(f"axis_mask {self.axis_mask} runs no axis or an unknown one")
        for axis_index in range(3):
            if self.axis_mask >> axis_index & 1 and self.axis_param_set[axis_index] >= len(self.param_sets):
                raise ValueError(f"axis {AXES[axis_index]} uses a parameter set that does not exist")
        shapes = {tuple(ps.pathway(t).n_units for t in TERMS) for ps in self.param_sets}
        if len(shapes) != 1:
            raise ValueError("every parameter set must have the same pathway sizes")
        if len(self.model_id) != 16:
            raise ValueError("model_id must be 16 bytes")

    @property
    def n_units(self) -> tuple[int, int, int]:
        ps = self.param_sets[0]
        return (ps.p.n_units, ps.i.n_units, ps.d.n_units)

    def active_axes(self) -> list[int]:
        return [a for a in range(3) if self.axis_mask >> a & 1]

    def for_axis(self, axis: int) -> ParamSet:
        return self.param_sets[self.axis_param_set[axis]]
