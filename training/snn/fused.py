"""Encoder, IWTA, CUBA-LIF and readout sum of a whole window as one autograd node, backward by hand.

Forward, per step and unit j (the equations of encoder.py, iwta.py, lif.py and readout.py, in their order
and with their float32 roundings, so the values are those of the composed modules)::

    tuned = b·x_p(j) + a;   z = U − tuned;   e = 1 − H(z)              encoder (H(z) = [z >= 0])
    q     = e of the pair partner;  D = e + ι·q;  I = D·w;  Δ = ι·(q − e)      ι = 1 on IWTA units, else 0
    r     = t + Δ;   m = max(r, −B);   t ← min(m, B);   θ = θ0 + k·t      counter, threshold
    c ← c·δi + I;   v' = v·δv + c;   u = v' − θ;   s = H(u);   v ← v' − s̄·θ      LIF, s̄ = s detached
    acc_p = Σ_j W_jp·s_j                                               readout sum, W = w_out per pathway

Backward: the adjoint of that recurrence, run from the last step to the first, with σ(y) the arctan
surrogate slope of ``surrogate.py``, g_· the gradient of the loss with respect to ·, and the carried
gradients g_c, g_v, g_t of the state after the step::

    g_s   = Σ_p W_jp·g_acc_p;   g_W += s·g_acc
    g_u   = (g_s − [no detach] θ·g_v)·σ(u)
    g_v'  = g_v + g_u;   ϱ = s·g_v + g_u  (= −g_θ)
    g_δv += g_v'·v_prev;   g_c ← g_c + g_v';   g_v ← g_v'·δv
    g_I   = g_c;   g_δi += g_c·c_prev;   g_c ← g_c·δi
    g_θ0 −= ϱ;   g_k −= ϱ·t;   g_t ← g_t − ϱ·k
    g_m   = g_t·f(B − m);   g_r = g_m·f(r + B);   g_B += (g_t − g_m) − (g_m − g_r);   g_t ← g_r;   g_Δ = g_r
    g_w  += g_I·D;   g_e = g_I·w − ι·g_Δ + partner(ι·(g_I·w + g_Δ))
    g_tuned = g_e·σ(z);   g_a += g_tuned;   g_b += g_tuned·x_p(j);   g_x_p = Σ_{j in p} g_tuned·b

with f(y) = 1 for y > 0, 1/2 for y = 0 and 0 for y < 0: the tie rule of torch's ``minimum``/``maximum``
backward (a saturated counter sits exactly on its bound, so ties are common and must match autograd).

Why (``docs/training.md``, "Training speed", has the measurements): composed from the mechanism modules,
each op of each step is an autograd node and every intermediate is a [T, B, A, N] tensor in fresh memory,
whose first-touch page faults cost as much as the arithmetic here. In this node a step is a few in-place
ops on reused [A, B, N] buffers, run on one thread; only the state (c, v, t) is kept, every
``CHECKPOINT_STEPS`` steps, and the backward pass recomputes each chunk's forward from its checkpoint
before running back through it. The per-pathway products (b·x, the uniforms' spread over the pairs, the
readout sum and their adjoints) are batched matrix products over the axes, exact where the forward needs
it: each output has one non-zero term.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from types import SimpleNamespace

import torch

CHECKPOINT_STEPS = 16  # steps between stored states: memory (T/16 states) against recompute chunk size
_SAVED = ("z", "r", "m", "tn", "theta", "c", "v", "u", "s")  # per step of a chunk, for the backward pass


@dataclass(frozen=True)
class WindowLayout:
    """The fixed structure of the unit axis: pathway membership, IWTA units, the draw scheme.

    ``membership``: [N, P] one-hot of each unit's pathway; ``iwta``: ι [N]; ``stratum_offset``: [N] Weyl
    offsets when the uniforms are drawn per pathway (``U = frac(u_p + c_j)``), None when drawn per unit."""

    membership: torch.Tensor
    iwta: torch.Tensor
    stratum_offset: torch.Tensor | None
    alpha: float
    detach_reset: bool

    def __post_init__(self) -> None:
        if not self.alpha > 0:
            raise ValueError(f"surrogate alpha must be positive, got {self.alpha}")


class _Constants:
    """Float32 0-dim tensors for the scalars of the loops: a Python float argument costs a conversion
    (a tensor allocation and copy) on every op, a 0-dim tensor takes the same scalar fast path without."""

    def __init__(self, alpha: float, like: torch.Tensor) -> None:
        def scalar(value: float) -> torch.Tensor:
            return torch.tensor(value, dtype=like.dtype, device=like.device)

        self.zero, self.one, self.half = scalar(0.0), scalar(1.0), scalar(0.5)
        self.surrogate_scale, self.surrogate_peak = scalar(math.pi / 2.0 * alpha), scalar(alpha / 2.0)


def surrogate_slope(y: torch.Tensor, k: _Constants, out: torch.Tensor) -> torch.Tensor:
    """σ(y) = (α/2)/(1 + (π/2·α·y)²) into ``out``, with the roundings of ``surrogate.spike_fn``'s backward."""
    torch.mul(y, k.surrogate_scale, out=out)
    return out.mul_(out).add_(k.one).reciprocal_().mul_(k.surrogate_peak)


def _pairs(values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Views of the even and the odd entries of the last axis (the two units of every pair)."""
    paired = values.view(*values.shape[:-1], -1, 2)
    return paired[..., 0], paired[..., 1]


def _tie_factor(y: torch.Tensor, k: _Constants) -> torch.Tensor:
    """f(y) = 1, 1/2, 0 for y > 0, y = 0, y < 0 (module docstring), in place."""
    return y.sign_().add_(k.one).mul_(k.half)


@contextmanager
def _one_thread():
    """Run the step loops on one intra-op thread, whatever the caller's setting.

    A step's tensors are small ([A, B, N] = 92 160 floats at the default size), so a second thread buys
    little and costs a fork/join per op; on a loaded machine, where the second core is often busy, each op
    then waits for it (measured: up to 20× slower with two threads while other processes run)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


class _Window:
    """The constants of one window in the [A, B, N] layout the loops run in, and the chunked forward."""

    def __init__(self, layout: WindowLayout, x, uniforms, params, readout_weights, batch: int) -> None:
        self.layout = layout
        self.x = x.permute(0, 2, 1, 3).contiguous()  # [T, A, B, P]
        self.uniforms = uniforms.permute(0, 2, 1, 3)  # [T, A, B, N or P], a view when per unit
        n_sets, n_units = params["offset"].shape
        self.shape = (n_sets, batch, n_units)
        membership_t = layout.membership.t().to(x.dtype)  # [P, N]
        self.spread = membership_t.expand(n_sets, *membership_t.shape).contiguous()  # [A, P, N]
        for name, value in params.items():
            setattr(self, name, value.unsqueeze(1))  # [A, 1, N]
        self.neg_bound = -self.bound
        self.tuning = (params["slope"].unsqueeze(1) * self.spread).contiguous()  # b per pathway [A, P, N]
        self.readout = readout_weights.contiguous()  # [A, N, P]
        self.x_steps, self.uniform_steps = self.x.unbind(0), self.uniforms.unbind(0)
        self.k = _Constants(layout.alpha, x)

    def workspace(self, steps: int) -> SimpleNamespace:
        """Buffers for ``steps`` steps: the saved values per step (tuples of [A, B, N] views), scratch."""
        new = self.x.new_empty
        ws = SimpleNamespace(**{n: new((steps, *self.shape)).unbind(0) for n in _SAVED})
        for n in ("tuned", "U", "e", "q", "D", "I", "d", "vp"):
            setattr(ws, n, new(self.shape))
        ws.e_pairs, ws.q_pairs = _pairs(ws.e), _pairs(ws.q)
        return ws

    def run(self, ws, first: int, steps: int, state: tuple, acc: torch.Tensor | None) -> tuple:
        """Steps ``first`` … ``first + steps − 1`` from ``state`` (c, v, t), per-step values into ``ws``,
        readout sums into ``acc`` [T, A, B, P] when given; returns the state after the last step.

        A one-step workspace is reused by every step (the forward pass, which keeps nothing): its slot
        then holds the state it updates in place, and stays in cache."""
        lay, iwta, k = self.layout, self.layout.iwta, self.k
        c_prev, v_prev, t_prev = state
        (e_even, e_odd), (q_even, q_odd) = ws.e_pairs, ws.q_pairs
        slots = len(ws.z)
        for index in range(steps):
            step, i = first + index, index % slots
            tuned = torch.bmm(self.x_steps[step], self.tuning, out=ws.tuned).add_(self.offset)
            if lay.stratum_offset is None:
                U = self.uniform_steps[step]
            else:
                U = torch.bmm(self.uniform_steps[step], self.spread, out=ws.U).add_(lay.stratum_offset)
                U.sub_(torch.ge(U, k.one, out=ws.d))  # U ← U − 1 where U >= 1 (exact); d is free here
            z = torch.sub(U, tuned, out=ws.z[i])
            e = torch.lt(z, k.zero, out=ws.e)
            q_even.copy_(e_odd)
            q_odd.copy_(e_even)
            q = ws.q
            torch.mul(torch.addcmul(e, iwta, q, out=ws.D), self.w_in, out=ws.I)
            drift = torch.sub(q, e, out=ws.d).mul_(iwta)
            r = torch.add(t_prev, drift, out=ws.r[i])
            t_new = torch.minimum(torch.maximum(r, self.neg_bound, out=ws.m[i]), self.bound, out=ws.tn[i])
            theta = torch.mul(self.thresh_add, t_new, out=ws.theta[i]).add_(self.theta0)
            c = torch.mul(c_prev, self.decay_i, out=ws.c[i]).add_(ws.I)
            vp = torch.mul(v_prev, self.decay_v, out=ws.vp).add_(c)
            s = torch.ge(torch.sub(vp, theta, out=ws.u[i]), k.zero, out=ws.s[i])
            v = torch.sub(vp, torch.mul(s, theta, out=ws.v[i]), out=ws.v[i])
            if acc is not None:
                torch.bmm(s, self.readout, out=acc[step])
            c_prev, v_prev, t_prev = c, v, t_new
        return c_prev, v_prev, t_prev


_PARAMS = ("offset", "slope", "w_in", "decay_i", "decay_v", "theta0", "thresh_add", "bound")


class _EncoderLifWindow(torch.autograd.Function):
    @staticmethod
    def forward(ctx, layout, x, uniforms, readout_weights, c0, v0, t0, *param_values):
        batch, steps = c0.shape[0], x.shape[0]
        window = _Window(
            layout, x, uniforms, dict(zip(_PARAMS, param_values, strict=True)), readout_weights, batch
        )
        state = tuple(s.transpose(0, 1).contiguous() for s in (c0, v0, t0))
        acc = x.new_empty((steps, *window.shape[:2], x.shape[-1]))
        ws = window.workspace(1)
        checkpoints = []
        with _one_thread():
            for first in range(0, steps, CHECKPOINT_STEPS):
                checkpoints.append(tuple(s.clone() for s in state))
                state = window.run(ws, first, min(CHECKPOINT_STEPS, steps - first), state, acc)
        ctx.window, ctx.checkpoints = window, checkpoints
        ctx.save_for_backward(x, readout_weights, *param_values)
        outputs = (acc.permute(0, 2, 1, 3), *(s.transpose(0, 1) for s in state))
        return tuple(o.contiguous() for o in outputs)

    @staticmethod
    def backward(ctx, g_acc, g_c_last, g_v_last, g_t_last):
        with _one_thread():
            return _backward(ctx, g_acc, g_c_last, g_v_last, g_t_last)


def _backward(ctx, g_acc, g_c_last, g_v_last, g_t_last):
    """The adjoint of ``_EncoderLifWindow.forward`` (module docstring), chunk by chunk from the last."""
    window, needs = ctx.window, ctx.needs_input_grad
    lay, iwta, k = window.layout, window.layout.iwta, window.k
    steps, shape = window.x.shape[0], window.shape
    # needs: layout, x, uniforms, readout_weights, c0, v0, t0, then _PARAMS
    want = dict(zip(_PARAMS, needs[7:], strict=True))
    need_enc = needs[1] or want["offset"] or want["slope"]
    need_counter = need_enc or want["bound"] or needs[6]  # g_t reaches the drift, B and t0 only

    def acc(flag: bool) -> torch.Tensor | None:
        return window.x.new_zeros(shape) if flag else None

    g_offset, g_w = acc(need_enc), acc(want["w_in"])
    g_di, g_dv, g_theta0, g_k, g_bound = (acc(want[n]) for n in _PARAMS[3:])
    g_tuning = window.x.new_zeros(window.tuning.shape) if want["slope"] else None  # Σ x_p·g_tuned
    g_readout = torch.zeros_like(window.readout) if needs[3] else None
    g_x = torch.zeros_like(window.x) if needs[1] else None
    g_acc = g_acc.permute(0, 2, 1, 3).contiguous().unbind(0)  # [A, B, P] per step
    g_x_steps = g_x.unbind(0) if g_x is not None else None
    readout_t = window.readout.transpose(1, 2).contiguous()  # [A, P, N]
    tuning_t = window.tuning.transpose(1, 2).contiguous()  # [A, N, P]
    gc, gv, gt = (g.transpose(0, 1).contiguous() for g in (g_c_last, g_v_last, g_t_last))
    new = window.x.new_empty
    gs, sig, gu, rho, f, gm, a, b = (new(shape) for _ in range(8))
    (a_even, a_odd), (b_even, b_odd) = _pairs(a), _pairs(b)
    ws = window.workspace(min(steps, CHECKPOINT_STEPS))
    (e_even, e_odd), (q_even, q_odd) = ws.e_pairs, ws.q_pairs
    for chunk in range(len(ctx.checkpoints) - 1, -1, -1):
        first = chunk * CHECKPOINT_STEPS
        count = min(CHECKPOINT_STEPS, steps - first)
        c0, v0, _ = ctx.checkpoints[chunk]
        window.run(ws, first, count, ctx.checkpoints[chunk], None)
        for i in range(count - 1, -1, -1):
            step = first + i
            s, u, r, m, t_new = ws.s[i], ws.u[i], ws.r[i], ws.m[i], ws.tn[i]
            c_prev = ws.c[i - 1] if i else c0
            v_prev = ws.v[i - 1] if i else v0
            torch.bmm(g_acc[step], readout_t, out=gs)
            if g_readout is not None:
                g_readout.baddbmm_(s.transpose(1, 2), g_acc[step])
            surrogate_slope(u, k, sig)
            if lay.detach_reset:
                torch.mul(gs, sig, out=gu)
            else:
                torch.addcmul(gs, ws.theta[i], gv, value=-1.0, out=gu).mul_(sig)
            torch.addcmul(gu, s, gv, out=rho)
            gv.add_(gu)  # now g_v'
            if g_dv is not None:
                g_dv.addcmul_(gv, v_prev)
            gc.add_(gv)
            gv.mul_(window.decay_v)
            if g_di is not None:
                g_di.addcmul_(gc, c_prev)
            if g_theta0 is not None:
                g_theta0.sub_(rho)
            if g_k is not None:
                g_k.addcmul_(rho, t_new, value=-1.0)
            if need_counter:
                gt.addcmul_(rho, window.thresh_add, value=-1.0)
                torch.mul(gt, _tie_factor(torch.sub(window.bound, m, out=f), k), out=gm)
                if g_bound is not None:
                    g_bound.add_(gt).sub_(gm, alpha=2.0)
                torch.mul(gm, _tie_factor(torch.add(r, window.bound, out=f), k), out=gt)  # g_r = g_Δ
                if g_bound is not None:
                    g_bound.add_(gt)
            if g_w is not None:
                e = torch.lt(ws.z[i], k.zero, out=ws.e)
                q_even.copy_(e_odd)
                q_odd.copy_(e_even)
                g_w.addcmul_(gc, torch.addcmul(e, iwta, ws.q, out=ws.D))
            if need_enc:
                torch.mul(gc, window.w_in, out=a)  # g_I·w
                torch.add(a, gt, out=b).mul_(iwta)
                a.addcmul_(iwta, gt, value=-1.0)
                a_even.add_(b_odd)
                a_odd.add_(b_even)  # a = g_e
                a.mul_(surrogate_slope(ws.z[i], k, sig))  # a = g_tuned
                g_offset.add_(a)
                if g_tuning is not None:
                    g_tuning.baddbmm_(window.x_steps[step].transpose(1, 2), a)
                if g_x is not None:
                    torch.bmm(a, tuning_t, out=g_x_steps[step])
            gc.mul_(window.decay_i)

    def per_unit(g: torch.Tensor | None, flag: bool) -> torch.Tensor | None:
        return g.sum(1) if flag else None

    g_slope = (g_tuning * window.spread).sum(1) if g_tuning is not None else None
    g_params = [per_unit(g_offset, want["offset"]), g_slope, per_unit(g_w, want["w_in"])]
    g_params += [
        per_unit(g, want[n]) for g, n in zip((g_di, g_dv, g_theta0, g_k, g_bound), _PARAMS[3:], strict=True)
    ]
    g_state = [g.transpose(0, 1) if need else None for g, need in zip((gc, gv, gt), needs[4:7], strict=True)]
    g_x = g_x.permute(0, 2, 1, 3) if g_x is not None else None
    return (None, g_x, None, g_readout, *g_state, *g_params)


def encoder_lif_window(
    layout: WindowLayout,
    x: torch.Tensor,
    uniforms: torch.Tensor,
    arrays: dict[str, torch.Tensor],
    readout_weights: torch.Tensor,
    current: torch.Tensor,
    voltage: torch.Tensor,
    counter: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Readout sums [T, B, A, P] and the final (current, voltage, counter) of a window (module docstring).

    ``x``: per-pathway inputs [T, B, A, P]; ``uniforms``: [T, B, A, N] per unit, or [T, B, A, P] per pathway
    when the layout has stratum offsets; ``arrays``: the per-unit parameters [A, N] of ``Pathway.unit_arrays``
    (concatenated); ``readout_weights``: W [A, N, P]; ``current``, ``voltage``, ``counter``: the state
    [B, A, N] before the first step."""
    names = ("enc_offset", "enc_slope", "w_in", "decay_i", "decay_v", "theta0", "thresh_add", "counter_bound")
    params = [arrays[n].expand(current.shape[1:]) for n in names]
    return _EncoderLifWindow.apply(layout, x, uniforms, readout_weights, current, voltage, counter, *params)
