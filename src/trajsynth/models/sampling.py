"""Generating trajectories from a trained decoder: unbiased and biased sampling.

Thesis Sections 3-1-2 and 3-1-3. The first input is the chosen gripper one-hot with a zero
translation and the identity rotation (z-normalised like the training inputs). At every step the
network's predictive distribution is sampled (gripper from its softmax, a component by the mixture
weights, then that Gaussian) and the sample is fed back as the next input. All n trajectories
advance together, one LSTM step per waypoint. The offsets are then de-normalised and integrated
from the start pose with :func:`trajsynth.data.offsets.integrate_offsets`, which renormalises the
rotation quaternions.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from ..data.offsets import integrate_offsets
from ..data.records import GRIPPER, GRIPPER_STATES, POSE
from .decoder import ROT, TRANS, TrajectoryDecoder
from .mdn import mixture_mode, sample_mixture

ZERO_OFFSET = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # no translation, identity quaternion (x y z w)


def _first_gripper_index(first_gripper, n: int) -> np.ndarray:
    if isinstance(first_gripper, str):
        if first_gripper not in GRIPPER_STATES:
            raise ValueError(f"first_gripper must be one of {GRIPPER_STATES}, got {first_gripper!r}")
        first_gripper = GRIPPER_STATES.index(first_gripper)
    index = np.broadcast_to(np.asarray(first_gripper), (n,))
    if not np.issubdtype(index.dtype, np.integer) or index.min() < 0 or index.max() > 2:
        raise ValueError(f"first_gripper must be 0, 1, 2 (open, close, hold) or their names, got {first_gripper!r}")
    return index.astype(np.int64)


def _broadcast_rows(a, n: int, width: int, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != width or a.shape[0] not in (1, n):
        raise ValueError(f"{name} must be ({width},), (1, {width}) or (n={n}, {width}), got shape {a.shape}")
    return np.array(np.broadcast_to(a, (n, width)))  # a writable copy (torch refuses read-only arrays)


@torch.no_grad()
def sample_trajectories(
    model: TrajectoryDecoder,
    n: int,
    steps: int = 25,
    *,
    context=None,
    start_pose,
    first_gripper,
    norm_mean,
    norm_std,
    bias: float = 0.0,
    bias_gripper: bool = False,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Sample n trajectories of ``steps`` waypoints.

    Arguments: ``context`` (C,), (1, C) or (n, C), None for a ``context_dim=0`` model;
    ``start_pose`` (7,) or (n, 7) position + quaternion of the first waypoint; ``first_gripper``
    an index 0/1/2 or name "open"/"close"/"hold", or (n,) of them; ``norm_mean``/``norm_std``
    (7,) the preprocessing statistics. ``bias`` b >= 0 sharpens the mixtures (Equations 3-17,
    3-18); ``math.inf`` takes the mean of the most probable component at every step. The thesis
    biases only the mixtures: ``bias_gripper=True`` also multiplies the gripper logits by
    (1 + b) (argmax for b = inf), making b -> inf fully deterministic. ``seed`` seeds a
    ``torch.Generator`` on the model's device; the global RNG is not touched.

    Returns numpy arrays:
    ``offsets`` (n, steps, 10) the sampled inputs in normalised space (row 0 = the first input);
    ``trajectories`` (n, steps, 10) absolute waypoints ``[open, close, hold, t(3), q(4)]``;
    ``means`` (n, steps-1, M, 3) for plots: where each translation component's mean would
    take the gripper, i.e. for the prediction of waypoint t+1 the absolute position of
    waypoint t plus that component's de-normalised mean offset; ``mean_weights``
    (n, steps-1, M) the (biased) weights of those components; ``gripper_probs`` (n, steps-1, 3).
    """
    cfg = model.config
    if n < 1 or steps < 1:
        raise ValueError(f"need n >= 1 and steps >= 1, got n={n}, steps={steps}")
    if not bias >= 0:
        raise ValueError(f"bias must be >= 0, got {bias!r}")
    device = next(model.parameters()).device
    mean = _broadcast_rows(norm_mean, 1, 7, "norm_mean")[0]
    std = _broadcast_rows(norm_std, 1, 7, "norm_std")[0]
    start_pose = _broadcast_rows(start_pose, n, 7, "start_pose")
    ctx = None
    if cfg.context_dim > 0:
        if context is None:
            raise ValueError(f"this decoder needs a context of width {cfg.context_dim}, got None")
        ctx = _broadcast_rows(context, n, cfg.context_dim, "context")
        ctx = torch.as_tensor(ctx, dtype=torch.float32, device=device)  # (n, C)
    elif context is not None and np.size(context) > 0:
        raise ValueError("context given but the model has context_dim=0 (variant 'none')")

    generator = torch.Generator(device=device).manual_seed(seed)
    greedy = math.isinf(bias)
    parse_bias = 0.0 if greedy else float(bias)

    x = torch.zeros(n, 1, 10, device=device)  # (n, 1, 10) the current input
    x[:, 0, GRIPPER] = F.one_hot(torch.as_tensor(_first_gripper_index(first_gripper, n), device=device), 3).float()
    x[:, 0, POSE] = torch.as_tensor((ZERO_OFFSET - mean) / std, dtype=torch.float32, device=device)
    inputs, comp_means, comp_weights, grip_probs = [x], [], [], []
    state = None
    was_training = model.training
    model.eval()
    for _ in range(steps - 1):
        raw, state = model.run(x, ctx, state)  # (n, 1, out)
        params = model.parse(raw[:, 0], bias=parse_bias)
        gripper_logits = params.gripper_logits
        if greedy and bias_gripper:
            gripper = gripper_logits.argmax(-1)
        else:
            scale = (1.0 + parse_bias) if bias_gripper else 1.0
            gripper = torch.multinomial(F.softmax(gripper_logits * scale, -1), 1, generator=generator)[:, 0]
        if greedy:
            trans, rot = mixture_mode(params.trans), mixture_mode(params.rot)
        else:
            trans, rot = sample_mixture(params.trans, generator), sample_mixture(params.rot, generator)
        x = torch.cat([F.one_hot(gripper, 3).float(), trans, rot], dim=-1)[:, None]  # (n, 1, 10) fed back
        inputs.append(x)
        comp_means.append(params.trans.means)  # (n, M, 3) normalised
        comp_weights.append(params.trans.weights)  # (n, M)
        grip_probs.append(F.softmax(gripper_logits, -1))
    model.train(was_training)

    offsets = torch.cat(inputs, dim=1).cpu().double().numpy()  # (n, steps, 10) normalised
    real = offsets.copy()
    real[..., POSE] = real[..., POSE] * std + mean
    real[..., ROT] /= np.maximum(np.linalg.norm(real[..., ROT], axis=-1, keepdims=True), 1e-12)
    trajectories = integrate_offsets(real, start_pose[:, :3], start_pose[:, 3:])
    M = cfg.n_mix_trans
    if steps > 1:
        means = torch.stack(comp_means, 1).cpu().double().numpy() * std[:3] + mean[:3]  # (n, steps-1, M, 3) offsets
        means = trajectories[:, :-1, None, TRANS] + means
        weights = torch.stack(comp_weights, 1).cpu().double().numpy()
        probs = torch.stack(grip_probs, 1).cpu().double().numpy()
    else:
        means, weights, probs = np.zeros((n, 0, M, 3)), np.zeros((n, 0, M)), np.zeros((n, 0, 3))
    return {
        "offsets": offsets,
        "trajectories": trajectories,
        "means": means,
        "mean_weights": weights,
        "gripper_probs": probs,
    }
