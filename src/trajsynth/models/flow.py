"""A whole-trajectory generator: conditional flow matching over the 25 waypoints in the part frame.

The RNN-MDN of the thesis integrates sampled offsets from a start pose and never sees where it
is, so its samples drift away from the part. This model instead generates every waypoint's
absolute pose at once (the part is the frame's origin), as Diffusion Policy generates action
sequences, but with the simpler flow-matching objective (Lipman et al. 2023): a velocity field
v(x_t, t | c) is regressed onto x1 - x0 along straight paths from Gaussian noise x0 to a
demonstration x1, and sampling integrates dx/dt = v from noise at t=0 to t=1 (Euler steps).

A trajectory is encoded as (T, 10) features, each column standardised with the training
statistics: the gripper's one-hot as +-1, the position, and the quaternion made sign-continuous
along the trajectory (q and -q are one rotation; a network should not have to learn that).
Decoding takes the gripper's argmax and renormalises the quaternion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..data.records import GRIPPER, N_FEATURES, QUATERNION


@dataclass
class FlowConfig:
    # The sizes come from the params file (evaluate.flow) and the data; no default here.
    steps: int  # waypoints per trajectory (the decoder's resolution)
    cond_dim: int  # conditioning features per pair (0: unconditional)
    hidden: int  # the velocity MLP's width: 250 numbers in, 250 out
    blocks: int  # residual blocks; deeper overfits ~900 demonstrations
    dropout: float  # in each block: the training set is small
    time_dim: int = 64  # sinusoidal embedding of the flow time t
    cond_dropout: float = 0.0  # chance a training context is zeroed (classifier-free style); 0: off


def canonical_quaternions(traj: np.ndarray) -> np.ndarray:
    """(..., T, 10) trajectories with each quaternion's sign flipped where needed so that
    consecutive ones agree (dot >= 0) and the first has w >= 0: the same rotations."""
    out = np.array(traj, dtype=np.float64, copy=True)
    q = out[..., QUATERNION]
    first = np.where(q[..., :1, 3:4] < 0, -1.0, 1.0)
    q[..., :1, :] *= first
    for t in range(1, q.shape[-2]):
        flip = np.sum(q[..., t, :] * q[..., t - 1, :], axis=-1, keepdims=True) < 0
        q[..., t, :] = np.where(flip, -q[..., t, :], q[..., t, :])
    out[..., QUATERNION] = q
    return out


@dataclass
class TrajectoryCoding:
    """The standardisation of trajectory features: (T, 10) mean and std from training demonstrations."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, traj: np.ndarray) -> TrajectoryCoding:
        x = _features(traj)
        return cls(mean=x.mean(axis=0), std=np.maximum(x.std(axis=0), 1e-3))

    def encode(self, traj: np.ndarray) -> np.ndarray:
        """(n, T, 10) trajectories -> (n, T * 10) standardised features (float32)."""
        x = (_features(traj) - self.mean) / self.std
        return x.reshape(len(x), -1).astype(np.float32)

    def decode(self, x: np.ndarray) -> np.ndarray:
        """(..., T * 10) features -> (..., T, 10) trajectories: one-hot gripper, unit quaternion."""
        x = np.asarray(x, dtype=np.float64)
        x = x.reshape(*x.shape[:-1], *self.mean.shape) * self.std + self.mean
        out = x.copy()
        out[..., GRIPPER] = np.eye(3)[np.argmax(x[..., GRIPPER], axis=-1)]
        q = x[..., QUATERNION]
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
        out[..., QUATERNION] = np.where(norm > 1e-9, q / np.maximum(norm, 1e-9), [0.0, 0.0, 0.0, 1.0])
        return out


def _features(traj: np.ndarray) -> np.ndarray:
    x = canonical_quaternions(traj)
    x[..., GRIPPER] = 2.0 * x[..., GRIPPER] - 1.0  # one-hot -> +-1: centred like the rest
    if x.shape[-1] != N_FEATURES:
        raise ValueError(f"a trajectory waypoint has {N_FEATURES} numbers, got {x.shape[-1]}")
    return x


def time_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    """(B,) flow times in [0, 1] -> (B, dim) sinusoids (as a Transformer's positions)."""
    half = dim // 2
    freqs = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=t.dtype, device=t.device) / half)
    angles = 100.0 * t[:, None] * freqs[None, :]  # (B, half): the fastest turns 100 radians over the flow
    return torch.cat([angles.sin(), angles.cos()], dim=1)


class Block(nn.Module):
    def __init__(self, width: int, dropout: float):
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.fc1 = nn.Linear(width, width)
        self.fc2 = nn.Linear(width, width)
        self.drop = nn.Dropout(dropout)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return h + self.fc2(self.drop(F.silu(self.fc1(self.norm(h)))))


class TrajectoryFlow(nn.Module):
    """The velocity field v(x_t, t | c) and its flow-matching loss."""

    def __init__(self, cfg: FlowConfig):
        super().__init__()
        self.cfg = cfg
        dim = cfg.steps * N_FEATURES
        self.inp = nn.Linear(dim + cfg.cond_dim + cfg.time_dim, cfg.hidden)
        self.blocks = nn.ModuleList(Block(cfg.hidden, cfg.dropout) for _ in range(cfg.blocks))
        self.out = nn.Linear(cfg.hidden, dim)

    def velocity(self, x: torch.Tensor, t: torch.Tensor, cond: torch.Tensor | None) -> torch.Tensor:
        parts = [x, time_embedding(t, self.cfg.time_dim)]  # (B, T*10), (B, time_dim)
        if self.cfg.cond_dim:
            parts.append(cond)  # (B, cond_dim)
        h = self.inp(torch.cat(parts, dim=1))
        for block in self.blocks:
            h = block(h)
        return self.out(F.silu(h))  # (B, T*10)

    def forward(self, x1: torch.Tensor, cond: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Flow-matching loss of demonstrations ``x1`` (B, T*10): returns (predicted velocity, loss)."""
        x0 = torch.randn_like(x1)
        t = torch.rand(len(x1), device=x1.device)
        xt = (1 - t[:, None]) * x0 + t[:, None] * x1
        if cond is not None and self.training and self.cfg.cond_dropout > 0:
            keep = (torch.rand(len(cond), 1, device=cond.device) >= self.cfg.cond_dropout).to(cond.dtype)
            cond = cond * keep
        v = self.velocity(xt, t, cond)
        return v, F.mse_loss(v, x1 - x0)

    @torch.no_grad()
    def sample(
        self, cond: torch.Tensor | None, n: int, *, n_steps: int = 16, noise_scale: float = 1.0, seed: int = 0
    ) -> torch.Tensor:
        """(n, T*10) samples (Euler steps from t=0 to 1); ``cond`` (n, cond_dim) or None.
        ``noise_scale`` < 1 starts nearer the mean: the flow's analogue of a sampling bias."""
        g = torch.Generator().manual_seed(seed)  # on the CPU: one seed, the same noise on any device
        device = self.inp.weight.device
        x = noise_scale * torch.randn(n, self.cfg.steps * N_FEATURES, generator=g).to(device)
        dt = 1.0 / n_steps
        for i in range(n_steps):
            t = torch.full((n,), i * dt, device=device)
            x = x + dt * self.velocity(x, t, cond)
        return x
