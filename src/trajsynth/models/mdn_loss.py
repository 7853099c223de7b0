"""The training loss of a mixture head, fused: -log p(target) straight from the raw outputs.

``fused_mixture_nll(raw, target, K, D, eps)`` is ``mixture_nll(parse_mixture(raw, K, D, eps),
target)`` (:mod:`trajsynth.models.mdn`, built on ``torch.distributions``), computed in one
compiled pass per row with its analytic gradient. Why it exists: at the thesis's sizes a step
holds 480 rows x 5 components of 3x3 and 4x4 factors, and autograd through the batched Cholesky
and triangular solves of the reference was the largest part of the mixture head's cost in a
training step; this pass removes most of it. The reference stays the definition: tests hold
this one to it, values and gradients, and sampling, the bias and scoring use the reference.

Per row and component k (Sigma_k = L_k L_k^T + eps I, C_k its Cholesky factor, d = x - mu_k,
r_k the component's responsibility, z = Sigma_k^-1 d; all in float64):

    log N_k    = -(|C_k^-1 d|^2 + D log 2 pi) / 2 - sum_i log C_k,ii
    d/d logit  = pi_k - r_k                          (the loss is -logsumexp(log pi + log N))
    d/d mu_k   = -r_k z
    d/d Sigma  = G = r_k (Sigma_k^-1 - z z^T) / 2,   so  d/d L_k = 2 G L_k (its lower triangle)
    d/d a_ii   = (2 G L)_ii sigmoid(a_ii)            (L's diagonal is softplus(a_ii))
"""

from __future__ import annotations

import math

import numpy as np
import torch
from numba import njit

from .mdn import mixture_output_size

LOG_2PI = math.log(2.0 * math.pi)


@njit(cache=True, nogil=True)
def _nll_and_grad(raw, target, K, D, eps, want_grad):  # noqa: C901 - one straight pass, kept together
    """raw (N, K(1 + D + D(D+1)/2)), target (N, D) -> nll (N,) float64, grad (N, R) d nll / d raw."""
    N, R = raw.shape
    n_tril = D * (D + 1) // 2
    nll = np.empty(N)
    grad = np.zeros((N, R), dtype=raw.dtype)
    L = np.zeros((K, D, D))
    C = np.zeros((D, D))
    Ci = np.zeros((K, D, D))  # C_k^-1
    y = np.zeros((K, D))  # C_k^-1 d
    G = np.zeros((D, D))
    z = np.zeros(D)
    score = np.zeros(K)  # log pi_k + log N_k
    log_w = np.zeros(K)
    for n in range(N):
        top = -np.inf
        for k in range(K):
            top = max(top, raw[n, k])
        total = 0.0
        for k in range(K):
            total += math.exp(raw[n, k] - top)
        for k in range(K):
            log_w[k] = raw[n, k] - top - math.log(total)
        for k in range(K):
            base, e = K + K * D + k * n_tril, 0
            for i in range(D):  # L: the raw entries in tril_indices order, softplus on the diagonal
                for j in range(D):
                    L[k, i, j] = 0.0
                for j in range(i + 1):
                    a = raw[n, base + e]
                    L[k, i, j] = max(a, 0.0) + math.log1p(math.exp(-abs(a))) if i == j else a
                    e += 1
            for j in range(D):  # C = chol(L L^T + eps I), column by column
                s = eps
                for q in range(j + 1):
                    s += L[k, j, q] * L[k, j, q]
                for q in range(j):
                    s -= C[j, q] * C[j, q]
                C[j, j] = math.sqrt(s) if s > 0 else math.nan  # NaN: the training loop names the term
                for i in range(j + 1, D):
                    s = 0.0
                    for q in range(j + 1):
                        s += L[k, i, q] * L[k, j, q]
                    for q in range(j):
                        s -= C[i, q] * C[j, q]
                    C[i, j] = s / C[j, j]
            half_log_det, maha = 0.0, 0.0
            for i in range(D):  # y = C^-1 (x - mu), forward substitution
                s = target[n, i] - raw[n, K + k * D + i]
                for q in range(i):
                    s -= C[i, q] * y[k, q]
                y[k, i] = s / C[i, i]
                maha += y[k, i] * y[k, i]
                half_log_det += math.log(C[i, i])
            score[k] = log_w[k] - 0.5 * (maha + D * LOG_2PI) - half_log_det
            if want_grad:
                for j in range(D):  # C^-1, lower triangular
                    for i in range(D):
                        Ci[k, i, j] = 0.0
                    Ci[k, j, j] = 1.0 / C[j, j]
                    for i in range(j + 1, D):
                        s = 0.0
                        for q in range(j, i):
                            s -= C[i, q] * Ci[k, q, j]
                        Ci[k, i, j] = s / C[i, i]
        top = -np.inf
        for k in range(K):
            top = max(top, score[k])
        total = 0.0
        for k in range(K):
            total += math.exp(score[k] - top)
        log_p = top + math.log(total)
        nll[n] = -log_p
        if not want_grad:
            continue
        for k in range(K):
            r = math.exp(score[k] - log_p)  # responsibility
            grad[n, k] = math.exp(log_w[k]) - r
            for i in range(D):  # z = Sigma^-1 d = C^-T y
                s = 0.0
                for q in range(i, D):
                    s += Ci[k, q, i] * y[k, q]
                z[i] = s
                grad[n, K + k * D + i] = -r * z[i]
            for i in range(D):  # G = r (Sigma^-1 - z z^T) / 2, Sigma^-1 = C^-T C^-1
                for j in range(D):
                    s = 0.0
                    for q in range(max(i, j), D):
                        s += Ci[k, q, i] * Ci[k, q, j]
                    G[i, j] = 0.5 * r * (s - z[i] * z[j])
            base, e = K + K * D + k * n_tril, 0
            for i in range(D):  # d/dL = 2 G L, then through the softplus of the diagonal
                for j in range(i + 1):
                    s = 0.0
                    for q in range(j, D):
                        s += G[i, q] * L[k, q, j]
                    g = 2.0 * s
                    if i == j:
                        g /= 1.0 + math.exp(-raw[n, base + e])
                    grad[n, base + e] = g
                    e += 1
    return nll, grad


class _FusedMixtureNLL(torch.autograd.Function):
    """Forward computes the loss and, when raw needs it, its gradient; backward scales it."""

    @staticmethod
    def forward(ctx, raw: torch.Tensor, target: torch.Tensor, n_mix: int, dim: int, eps: float) -> torch.Tensor:
        lead = raw.shape[:-1]
        flat_raw = raw.detach().reshape(-1, raw.shape[-1]).contiguous().cpu().numpy()
        flat_target = target.detach().reshape(-1, dim).to(raw.dtype).contiguous().cpu().numpy()
        nll, grad = _nll_and_grad(flat_raw, flat_target, n_mix, dim, float(eps), raw.requires_grad)
        ctx.save_for_backward(torch.from_numpy(grad).reshape(raw.shape).to(raw.device))
        return torch.from_numpy(nll).to(dtype=raw.dtype, device=raw.device).reshape(lead)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        (grad,) = ctx.saved_tensors
        return grad_out[..., None] * grad, None, None, None, None


def fused_mixture_nll(raw: torch.Tensor, target: torch.Tensor, n_mix: int, dim: int, eps: float) -> torch.Tensor:
    """-log p(target) of the mixture the raw outputs describe (no sampling bias): (..., R), (..., D) -> (...)."""
    expected = mixture_output_size(n_mix, dim)
    if raw.shape[-1] != expected:
        raise ValueError(f"mixture of {n_mix} x {dim}-D needs {expected} raw outputs, got last axis {raw.shape[-1]}")
    if target.shape != (*raw.shape[:-1], dim):
        raise ValueError(f"target must be {(*raw.shape[:-1], dim)}, got {tuple(target.shape)}")
    return _FusedMixtureNLL.apply(raw, target, n_mix, dim, eps)
