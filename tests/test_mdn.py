"""The mixture density head: densities against scipy, the bias, sampling."""

import math

import numpy as np
import pytest
import torch
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

from trajsynth.models.mdn import (
    mixture_mode,
    mixture_nll,
    mixture_output_size,
    n_tril,
    parse_mixture,
    sample_mixture,
)
from trajsynth.models.mdn_loss import fused_mixture_nll

EPS = 1e-4


def reference_mixture(raw: np.ndarray, K: int, D: int, eps: float, bias: float = 0.0):
    """Independent numpy rebuild of the documented raw layout: weights, means, covariances."""
    logits = raw[:K] * (1 + bias)
    log_w = logits - logsumexp(logits)
    means = raw[K : K + K * D].reshape(K, D)
    entries = raw[K + K * D :].reshape(K, n_tril(D))
    covs = []
    for k in range(K):
        L = np.zeros((D, D))
        L[np.tril_indices(D)] = entries[k]
        L[np.diag_indices(D)] = np.logaddexp(0.0, np.diag(L))  # softplus
        covs.append((L @ L.T + eps * np.eye(D)) / (1 + bias))
    return log_w, means, np.stack(covs)


def reference_nll(raw, target, K, D, eps, bias=0.0):
    log_w, means, covs = reference_mixture(raw, K, D, eps, bias)
    comps = [log_w[k] + multivariate_normal.logpdf(target, means[k], covs[k]) for k in range(K)]
    return -logsumexp(comps)


@pytest.mark.parametrize("D", [3, 4])
@pytest.mark.parametrize("K", [1, 3, 5])
@pytest.mark.parametrize("bias", [0.0, 0.7])
def test_nll_matches_scipy(D, K, bias):
    rng = np.random.default_rng(10 * D + K)
    B = 6
    raw = rng.normal(size=(B, mixture_output_size(K, D)))
    target = rng.normal(size=(B, D)) * 1.5
    params = parse_mixture(torch.tensor(raw), K, D, EPS, bias=bias)
    ours = mixture_nll(params, torch.tensor(target)).numpy()
    expected = np.array([reference_nll(raw[b], target[b], K, D, EPS, bias) for b in range(B)])
    np.testing.assert_allclose(ours, expected, rtol=1e-5, atol=1e-5)


def test_nll_float32_matches_scipy():
    # The model runs in float32: its density must still agree closely.
    rng = np.random.default_rng(3)
    raw = rng.normal(size=(5, mixture_output_size(5, 4))).astype(np.float32)
    target = rng.normal(size=(5, 4)).astype(np.float32)
    ours = mixture_nll(parse_mixture(torch.tensor(raw), 5, 4, EPS), torch.tensor(target)).numpy()
    expected = [reference_nll(raw[b].astype(float), target[b].astype(float), 5, 4, EPS) for b in range(5)]
    np.testing.assert_allclose(ours, expected, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("D", [3, 4])
def test_weights_and_covariances_are_valid(D):
    K = 5
    raw = torch.randn(4, 7, mixture_output_size(K, D), dtype=torch.float64) * 3
    params = parse_mixture(raw, K, D, EPS)
    torch.testing.assert_close(params.weights.sum(-1), torch.ones(4, 7, dtype=torch.float64))
    cov = params.covariance
    assert cov.shape == (4, 7, K, D, D)
    torch.testing.assert_close(cov, cov.mT)
    eig = torch.linalg.eigvalsh(cov)
    assert (eig >= EPS * (1 - 1e-6)).all()  # L L^T + eps I has every eigenvalue >= eps
    # scale_tril really is the Cholesky factor (lower-triangular, positive diagonal).
    assert torch.equal(params.scale_tril, params.scale_tril.tril())
    assert (torch.diagonal(params.scale_tril, dim1=-2, dim2=-1) > 0).all()


def test_bias_sharpens_weights_and_shrinks_covariance():
    K, D, b = 4, 3, 2.0
    raw = torch.randn(3, mixture_output_size(K, D), dtype=torch.float64)
    plain, biased = parse_mixture(raw, K, D, EPS), parse_mixture(raw, K, D, EPS, bias=b)
    torch.testing.assert_close(biased.covariance, plain.covariance / (1 + b))  # Eq. 3-18
    logits = raw[:, :K] * (1 + b)
    torch.testing.assert_close(biased.weights, torch.softmax(logits, -1))  # Eq. 3-17
    assert (biased.weights.max(-1).values >= plain.weights.max(-1).values).all()


def test_large_bias_returns_mean_of_most_probable_component():
    K, D = 5, 4
    g = torch.Generator().manual_seed(0)
    raw = torch.randn(200, mixture_output_size(K, D), generator=g)
    raw[:, :K] = torch.randn(200, K, generator=g) * 2  # clear winners
    raw[:, K + K * D :] *= 0.3  # component stds below ~1, so ~0.03 after the bias
    mode = mixture_mode(parse_mixture(raw, K, D, EPS))
    best = raw[:, :K].argmax(-1)
    torch.testing.assert_close(mode, raw[:, K : K + K * D].reshape(200, K, D)[torch.arange(200), best])
    near = sample_mixture(parse_mixture(raw, K, D, EPS, bias=1000.0), g)
    far = sample_mixture(parse_mixture(raw, K, D, EPS, bias=0.0), g)
    assert (near - mode).abs().max() < 0.2  # std shrinks by sqrt(1001) ~ 32
    assert (far - mode).abs().max() > 1.0  # unbiased draws do wander: the check above can fail


def test_samples_follow_the_mixture():
    K, D, n = 3, 3, 200_000
    raw = torch.randn(mixture_output_size(K, D), dtype=torch.float64, generator=torch.Generator().manual_seed(4))
    params = parse_mixture(raw.expand(n, -1), K, D, EPS)
    x = sample_mixture(params, torch.Generator().manual_seed(1))
    w, mu, cov = params.weights[0], params.means[0], params.covariance[0]
    mean = (w[:, None] * mu).sum(0)
    second = (w[:, None, None] * (cov + mu[:, :, None] * mu[:, None, :])).sum(0)
    torch.testing.assert_close(x.mean(0), mean, atol=0.02, rtol=0)
    torch.testing.assert_close(torch.cov(x.T), second - mean[:, None] * mean[None, :], atol=0.03, rtol=0)
    again = sample_mixture(params, torch.Generator().manual_seed(1))
    assert torch.equal(x, again)  # the generator fully determines the draw


def test_parse_rejects_bad_input():
    raw = torch.randn(2, mixture_output_size(5, 3))
    with pytest.raises(ValueError, match="bias"):
        parse_mixture(raw, 5, 3, EPS, bias=-0.5)
    with pytest.raises(ValueError, match="bias"):
        parse_mixture(raw, 5, 3, EPS, bias=math.inf)
    with pytest.raises(ValueError, match="raw outputs"):
        parse_mixture(raw, 5, 4, EPS)


def test_extreme_outputs_stay_finite():
    # Huge L entries in float32 would lose eps I in L L^T: the float64 Cholesky keeps it.
    K, D = 5, 4
    raw = torch.randn(50, mixture_output_size(K, D)) * 300
    params = parse_mixture(raw, K, D, EPS)
    assert torch.isfinite(params.scale_tril).all()
    assert torch.isfinite(mixture_nll(params, torch.randn(50, D))).all()
    # A nearly zero L: the density is capped by eps, not infinite.
    raw = torch.zeros(1, mixture_output_size(K, D))
    rows, cols = torch.tril_indices(D, D)
    diagonal = K + K * D + torch.arange(K)[:, None] * n_tril(D) + torch.nonzero(rows == cols).T  # (K, D)
    raw[:, diagonal.flatten()] = -80.0  # softplus(-80) ~ 0: L ~ 0, Sigma ~ eps I
    nll = mixture_nll(parse_mixture(raw, K, D, EPS), raw[:, K : K + D])
    assert torch.isfinite(nll).all()
    np.testing.assert_allclose(nll.item(), 0.5 * D * math.log(2 * math.pi * EPS), rtol=1e-4)


# -- the fused training loss (models/mdn_loss.py) against the torch.distributions reference ----


@pytest.mark.parametrize("D", [3, 4])
@pytest.mark.parametrize("K", [1, 5])
def test_fused_loss_equals_reference_value_and_gradient(D, K):
    # float64 end to end, so any difference is the formula's, not rounding's
    g = torch.Generator().manual_seed(D * 10 + K)
    raw = (torch.randn(7, 3, mixture_output_size(K, D), generator=g, dtype=torch.float64) * 1.5).requires_grad_()
    target = torch.randn(7, 3, D, generator=g, dtype=torch.float64) * 2
    reference = -parse_mixture(raw, K, D, EPS).distribution().log_prob(target)  # (7, 3)
    weights = torch.rand(7, 3, generator=g, dtype=torch.float64)  # a non-uniform upstream gradient
    (ref_grad,) = torch.autograd.grad((reference * weights).sum(), raw)
    fused = fused_mixture_nll(raw, target, K, D, EPS)
    (fused_grad,) = torch.autograd.grad((fused * weights).sum(), raw)
    torch.testing.assert_close(fused, reference, rtol=1e-10, atol=1e-10)
    torch.testing.assert_close(fused_grad, ref_grad, rtol=1e-6, atol=1e-8)
    assert fused_grad[..., K + K * D :].abs().sum() > 0  # the covariance entries do get a gradient


def test_fused_loss_passes_gradcheck():
    raw = torch.randn(4, mixture_output_size(3, 4), dtype=torch.float64, requires_grad=True)
    target = torch.randn(4, 4, dtype=torch.float64)
    assert torch.autograd.gradcheck(lambda r: fused_mixture_nll(r, target, 3, 4, EPS), (raw,), eps=1e-6, atol=1e-5)


def test_fused_loss_float32_matches_scipy_and_rejects_bad_shapes():
    rng = np.random.default_rng(3)
    raw = rng.normal(size=(5, mixture_output_size(5, 4))).astype(np.float32)
    target = rng.normal(size=(5, 4)).astype(np.float32)
    ours = fused_mixture_nll(torch.tensor(raw), torch.tensor(target), 5, 4, EPS)
    assert ours.dtype == torch.float32
    expected = [reference_nll(raw[b].astype(float), target[b].astype(float), 5, 4, EPS) for b in range(5)]
    np.testing.assert_allclose(ours.numpy(), expected, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="raw outputs"):
        fused_mixture_nll(torch.tensor(raw), torch.tensor(target), 5, 3, EPS)
    with pytest.raises(ValueError, match="target must be"):
        fused_mixture_nll(torch.tensor(raw), torch.tensor(target[:, :3]), 5, 4, EPS)
