"""Mixture density head: full-covariance Gaussian mixtures for the decoder's offsets.

Thesis Section 3-1-1: every mixture component j outputs a weight logit, a mean and a
lower-triangular matrix L; the covariance is ``Sigma = L L^T + eps I`` (Equation 3-12), so it
is symmetric positive definite whatever the network outputs. Three pieces, as in the MDN
implementations this project imitates:

1. :func:`parse_mixture`: raw network outputs -> :class:`MixtureParams` (log weights, means,
   Cholesky factor of Sigma), with the sampling bias b of Equations 3-17 and 3-18 applied.
2. :func:`mixture_nll`: the negative log density of Equations 3-9 / 3-10, in log space
   throughout (``logsumexp`` over the components: no ``log(sum(prob))`` underflow). It is what
   ``torch.distributions``' ``MixtureSameFamily`` of ``MultivariateNormal(scale_tril=...)``
   computes (:meth:`MixtureParams.distribution`, which the tests hold it to), written for D <= 4:
   the Mahalanobis term by forward substitution instead of a batched triangular solve, which on
   thousands of 3x3 / 4x4 factors costs more than the two LSTM layers' backward.
3. :func:`sample_mixture` / :func:`mixture_mode`: a draw (component by weight, then the
   Gaussian; Section 3-1-2) with an explicit ``torch.Generator``, and the b -> infinity
   limit, the mean of the most probable component (Section 3-1-3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch.distributions import Categorical, MixtureSameFamily, MultivariateNormal


def n_tril(dim: int) -> int:
    """Entries of a dim x dim lower-triangular matrix: 6 for 3-D, 10 for 4-D (Section 3-1-1)."""
    return dim * (dim + 1) // 2


def mixture_output_size(n_mix: int, dim: int) -> int:
    """Raw outputs one mixture needs: per component a logit, a mean and the entries of L."""
    return n_mix * (1 + dim + n_tril(dim))


@dataclass
class MixtureParams:
    """Parameters of K full-covariance Gaussians in D dimensions, for any leading shape (...)."""

    log_weights: torch.Tensor  # (..., K) log pi, normalised (log_softmax)
    means: torch.Tensor  # (..., K, D)
    scale_tril: torch.Tensor  # (..., K, D, D) Cholesky factor of the (biased) covariance

    @property
    def weights(self) -> torch.Tensor:
        """(..., K) mixture weights pi, summing to one (Equation 3-6)."""
        return self.log_weights.exp()

    @property
    def covariance(self) -> torch.Tensor:
        """(..., K, D, D) the covariance Sigma (divided by 1 + b where a bias was applied)."""
        return self.scale_tril @ self.scale_tril.mT

    def distribution(self) -> MixtureSameFamily:
        """The mixture as a ``torch.distributions`` object (Equations 3-9, 3-10).

        Argument validation is off: the training loop checks the loss for NaN/inf itself and
        reports which term diverged, which a validation ``ValueError`` here would pre-empt.
        """
        mix = Categorical(logits=self.log_weights, validate_args=False)
        comp = MultivariateNormal(self.means, scale_tril=self.scale_tril, validate_args=False)
        return MixtureSameFamily(mix, comp, validate_args=False)


def lower_triangular(entries: torch.Tensor, dim: int) -> torch.Tensor:
    """(..., dim(dim+1)/2) raw entries -> (..., dim, dim) lower-triangular L, positive diagonal.

    The diagonal goes through softplus so L itself is a valid Cholesky factor and
    ``L L^T`` is well conditioned near the optimum rather than accidentally singular.
    """
    rows, cols = torch.tril_indices(dim, dim, device=entries.device)
    L = entries.new_zeros(*entries.shape[:-1], dim, dim)
    L[..., rows, cols] = entries
    diag = torch.diagonal(L, dim1=-2, dim2=-1)  # (..., dim)
    return L + torch.diag_embed(F.softplus(diag) - diag)


def parse_mixture(raw: torch.Tensor, n_mix: int, dim: int, eps: float, bias: float = 0.0) -> MixtureParams:
    """Raw outputs (..., K(1 + D + D(D+1)/2)) -> :class:`MixtureParams`.

    Layout of the last axis: K logits, then K means of D, then K sets of L entries.
    ``Sigma = L L^T + eps I`` (Equation 3-12). The sampling bias b >= 0 multiplies the logits by
    (1 + b) before the softmax (Equation 3-17) and divides Sigma by (1 + b) (Equation 3-18),
    i.e. the Cholesky factor by sqrt(1 + b); b = 0 leaves the model's distribution untouched.

    The Cholesky factor of Sigma is computed in float64: ``L L^T`` of a float32 L with large
    entries can lose the eps I that keeps it positive definite. Should the factorisation still
    fail, that component's factor is NaN, so the loss turns NaN and the training loop names it
    (instead of a silently wrong density).
    """
    if not (bias >= 0 and math.isfinite(bias)):
        raise ValueError(f"sampling bias must be a finite number >= 0, got {bias!r} (use mixture_mode for b -> inf)")
    expected = mixture_output_size(n_mix, dim)
    if raw.shape[-1] != expected:
        raise ValueError(f"mixture of {n_mix} x {dim}-D needs {expected} raw outputs, got last axis {raw.shape[-1]}")
    lead = raw.shape[:-1]
    logits, means, tril = raw.split([n_mix, n_mix * dim, n_mix * n_tril(dim)], dim=-1)
    log_weights = F.log_softmax(logits * (1.0 + bias), dim=-1)  # (..., K)
    means = means.reshape(*lead, n_mix, dim)  # (..., K, D)
    L = lower_triangular(tril.reshape(*lead, n_mix, n_tril(dim)), dim)  # (..., K, D, D)
    L64 = L.double()
    eye = torch.eye(dim, dtype=torch.float64, device=raw.device)
    sigma = L64 @ L64.mT + eps * eye  # (..., K, D, D)
    chol, info = torch.linalg.cholesky_ex(sigma)
    chol = torch.where((info != 0)[..., None, None], torch.full_like(chol, math.nan), chol)
    scale_tril = (chol / math.sqrt(1.0 + bias)).to(raw.dtype)
    return MixtureParams(log_weights, means, scale_tril)


def mixture_nll(params: MixtureParams, target: torch.Tensor) -> torch.Tensor:
    """-log sum_j pi_j N(target | mu_j, Sigma_j), Equations 3-9 / 3-10; (..., D) -> (...).

    With Sigma_j = C_j C_j^T (``scale_tril``): log N_j = -(|C_j^-1 (x - mu_j)|^2 + D log 2 pi) / 2
    - sum_i log C_j,ii; the same value as ``params.distribution().log_prob(target)``.
    """
    diff = target[..., None, :] - params.means  # (..., K, D)
    white = _solve_lower(params.scale_tril, diff)  # (..., K, D): C^-1 (x - mu)
    D = diff.shape[-1]
    half_log_det = torch.diagonal(params.scale_tril, dim1=-2, dim2=-1).log().sum(-1)  # (..., K)
    log_normal = -0.5 * (white.square().sum(-1) + D * math.log(2 * math.pi)) - half_log_det  # (..., K)
    return -torch.logsumexp(params.log_weights + log_normal, dim=-1)


def _solve_lower(tril: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., D, D) lower-triangular C and (..., D) b -> C^-1 b, by forward substitution: D small
    steps of elementwise work, where a batched ``solve_triangular`` pays per tiny matrix."""
    rows: list[torch.Tensor] = []
    for i in range(b.shape[-1]):
        r = b[..., i]
        if rows:
            r = r - (tril[..., i, :i] * torch.stack(rows, dim=-1)).sum(-1)
        rows.append(r / tril[..., i, i])
    return torch.stack(rows, dim=-1)


def mixture_mode(params: MixtureParams) -> torch.Tensor:
    """(..., D) the mean of the most probable component: the b -> infinity limit of Section 3-1-3."""
    best = params.log_weights.argmax(dim=-1)  # (...)
    index = best[..., None, None].expand(*best.shape, 1, params.means.shape[-1])
    return params.means.gather(-2, index).squeeze(-2)


def sample_mixture(params: MixtureParams, generator: torch.Generator | None = None) -> torch.Tensor:
    """One draw per leading index, (...) -> (..., D) (Section 3-1-2).

    A component is chosen by the weights, then x = mu + L z with z ~ N(0, I). This is the
    sampler of ``MixtureSameFamily``, written out only because ``Distribution.sample`` cannot
    take a ``torch.Generator``, and sampling must be reproducible without touching the global RNG.
    """
    lead = params.log_weights.shape[:-1]
    K, D = params.means.shape[-2:]
    probs = params.weights.reshape(-1, K)
    component = torch.multinomial(probs, 1, generator=generator).reshape(*lead)  # (...)
    mean = params.means.gather(-2, component[..., None, None].expand(*lead, 1, D)).squeeze(-2)  # (..., D)
    tril = params.scale_tril.gather(-3, component[..., None, None, None].expand(*lead, 1, D, D)).squeeze(-3)
    z = torch.randn(*lead, D, 1, generator=generator, dtype=mean.dtype, device=mean.device)
    return mean + (tril @ z).squeeze(-1)
