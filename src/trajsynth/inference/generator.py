"""A trained RNN-MDN decoder as it answers: contexts in, sampled trajectories out.

Used alike by the evaluation (the thesis tables, the folds), the model bundle and the
``generate`` command, so every path samples a decoder the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..data.preprocess import normalised_offsets
from ..data.records import GRIPPER_STATES
from ..models.decoder import build_context
from ..models.sampling import sample_trajectories


@dataclass
class Generator:
    """A trained decoder with what sampling needs; ``variant`` says which context it reads.

    A ``guided`` decoder (retrieval-conditioned) also reads a retrieved trajectory, its guide:
    its context ends with the guide's normalised offsets, (steps * 10) numbers."""

    model: object
    variant: str
    norm_mean: np.ndarray
    norm_std: np.ndarray
    steps: int = 25
    guided: bool = False

    def guide_features(self, guide: np.ndarray) -> np.ndarray:
        """(n, steps, 10) retrieved trajectories -> (n, steps * 10) context entries."""
        guide = np.asarray(guide, dtype=np.float64)
        if guide.ndim != 3 or guide.shape[1:] != (self.steps, 10):
            raise ValueError(f"a guide is (n, {self.steps}, 10) trajectories, got shape {guide.shape}")
        return normalised_offsets(guide, self.norm_mean, self.norm_std).reshape(len(guide), -1)

    def generate(
        self,
        embedding,
        start_pose,
        first_gripper,
        *,
        n_samples: int,
        bias: float,
        seed: int,
        guide: np.ndarray | None = None,
    ) -> np.ndarray:
        """(n, n_samples, steps, 10) trajectories for n contexts, all batched in one call;
        ``guide`` (n, steps, 10): the retrieved trajectory a guided decoder reads (else None)."""
        n = len(start_pose)
        if self.guided != (guide is not None):
            raise ValueError("a guided decoder needs a guide, and only a guided one takes it")
        first_gripper = [GRIPPER_STATES.index(g) if isinstance(g, str) else int(g) for g in first_gripper]
        rep = lambda a: np.repeat(np.asarray(a), n_samples, axis=0)  # noqa: E731 - sample-major copies
        context = None
        if self.variant != "none":
            context = build_context(
                torch.as_tensor(rep(embedding), dtype=torch.float32),
                torch.as_tensor(rep(start_pose), dtype=torch.float32),
                self.variant,
                embedding_dim=np.asarray(embedding).shape[1],
            ).numpy()
        if guide is not None:
            g = rep(self.guide_features(guide))  # (n * S, T * 10)
            context = g if context is None else np.concatenate([context, g], axis=1)  # (n * S, E + 7 + T * 10)
        out = sample_trajectories(
            self.model,
            n * n_samples,
            self.steps,
            context=context,
            start_pose=rep(start_pose),
            first_gripper=rep(first_gripper),
            norm_mean=self.norm_mean,
            norm_std=self.norm_std,
            bias=bias,
            seed=seed,
        )
        return out["trajectories"].reshape(n, n_samples, self.steps, 10)

    def hallucinate(self, n: int, status: str, *, bias: float, seed: int) -> np.ndarray:
        """Section 5-4-2: from a zero offset and the identity pose, no context (n, steps, 10)."""
        pose = np.tile([0.0, 0, 0, 0, 0, 0, 1], (n, 1))
        emb = np.zeros((n, 0))
        if self.variant != "none":
            raise ValueError("hallucination needs the model without context (variant 'none')")
        return self.generate(emb, pose, [status] * n, n_samples=1, bias=bias, seed=seed)[:, 0]
