"""The trajectory decoder: a 2-layer LSTM with skip connections and a mixture density head.

Thesis Sections 3-1-1 (architecture, loss) and 3-2-1 (conditioning on a context c). Per step
the input x_t is a gripper one-hot (3), a translation offset (3) and a rotation-offset
quaternion (4), the offsets z-normalised as preprocessing stored them (``dec_inputs``). The
context c (embedding + start pose, :func:`build_context`) joins x_t at the first layer at every
step (Equation 3-19, Figure 3-2). As in Graves' handwriting network (thesis Figure 2-2) the
input also feeds every higher layer and every layer feeds the output layer (Equations 2-1,
2-2). The output parameterises Pr(x_{t+1} | y_t) (Equations 3-7 to 3-11): a 3-way softmax
for the gripper and two mixtures of full-covariance Gaussians (:mod:`trajsynth.models.mdn`).

Parameter count: 909,440 at the defaults (context_dim 32), 876,672 without context. The
thesis reports "roughly 830,000" (Section 5-4-1), which matches a plain stack without skip
connections, output from the top layer only, and one bias per gate (TensorFlow's LSTM cell):
10->256->256 LSTMs plus a 256->128 output layer is 831,616. The difference is ours by design:
the skip connections (+10,240 input->layer 2, +32,896 layer 1->output), PyTorch's two bias
vectors per LSTM (+2,048) and, when conditioned, the context inputs (+32,768).

References: A. Graves, "Generating Sequences With Recurrent Neural Networks", 2013;
the structure follows nanoGPT's model.py (config dataclass, forward returning (output, loss)).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ..config.schema import CONTEXT_VARIANTS, Config
from ..data.records import GRIPPER
from ..data.records import POSITION as TRANS  # offsets keep the waypoint layout: the translation head's columns
from ..data.records import QUATERNION as ROT  # ... and the rotation head's
from ..errors import ConfigError
from ..io import MODEL_MISMATCH, load_torch, reading, save_torch
from .mdn import MixtureParams, mixture_nll, mixture_output_size, parse_mixture
from .mdn_loss import fused_mixture_nll

START_POSE_DIM = 7  # position (3) + quaternion (4)

LSTMState = list[tuple[torch.Tensor, torch.Tensor]]  # per layer (h, c), each (1, B, H)


@dataclass
class TrajectoryDecoderConfig:
    # The sizes come from params.yaml (decoder.*, n_mix_*, dropout), their ranges from the config
    # schema; no default here, so the value has one home. The thesis's: 2 x 256 LSTM, 5 + 5 mixtures.
    context_dim: int  # embedding (M_enc = 25) + start pose (7) = 32; 0 = unconditioned ("none")
    hidden_size: int  # LSTM units per layer (Section 5-4-1)
    num_layers: int  # stacked LSTM layers (Section 5-4-1)
    n_mix_trans: int  # M translation components: "choices" for the next move (Section 5-4-1)
    n_mix_rot: int  # N rotation components
    # Sigma = L L^T + eps I (Eq. 3-12). In z-normalised units (std 1) 1e-4 floors every std at 0.01,
    # which bounds the density on degenerate (constant) data, so the loss stays finite.
    eps: float
    dropout: float  # on every LSTM layer's output; the thesis's "keep 0.8" is 0.2
    input_dim: int = 10  # gripper one-hot (3) + translation offset (3) + rotation quaternion (4): the format's

    def __post_init__(self) -> None:
        for key in ("input_dim", "hidden_size", "num_layers", "n_mix_trans", "n_mix_rot"):
            if getattr(self, key) < 1:
                raise ConfigError(key, f"must be >= 1, got {getattr(self, key)}")
        if self.input_dim != 10:
            reason = f"the head predicts gripper 3 + translation 3 + rotation 4 = 10 values, not {self.input_dim}"
            raise ConfigError("input_dim", reason)
        if self.context_dim < 0:
            raise ConfigError("context_dim", f"must be >= 0, got {self.context_dim}")
        if not self.eps > 0:
            raise ConfigError("eps", f"must be > 0 (it keeps Sigma positive definite), got {self.eps}")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError("dropout", f"must be in [0, 1), got {self.dropout}")


def decoder_config(c: Config, context_dim: int) -> TrajectoryDecoderConfig:
    """The decoder the params file describes (``decoder.*``, ``n_mix_trans``, ``n_mix_rot``,
    ``dropout``; the last three at the top level, where sweeps set them) for a context of
    ``context_dim`` numbers (:func:`context_dim_for`)."""
    d = c.decoder
    return TrajectoryDecoderConfig(
        context_dim=context_dim,
        hidden_size=d.hidden_size,
        num_layers=d.num_layers,
        n_mix_trans=c.n_mix_trans,
        n_mix_rot=c.n_mix_rot,
        eps=d.eps,
        dropout=c.dropout,
    )


def context_dim_for(variant: str, embedding_dim: int = 25) -> int:
    """Context width a variant needs: 0 for "none", embedding + start pose otherwise."""
    _check_variant(variant)
    return 0 if variant == "none" else embedding_dim + START_POSE_DIM


def build_context(embedding, start_pose, variant: str, embedding_dim: int = 25) -> torch.Tensor:
    """c = [embedding (E), start position (3), start quaternion (4)] -> (B, E + 7) float32.

    The four rows of thesis Table 5-3: "full" keeps both parts; "start_pose" zeroes the
    embedding entries and "embedding" the start-pose entries (the width stays E + 7, as in the
    thesis's baselines); "none" (hallucination, Section 5-4) returns a (B, 0) context: that
    model is built with ``context_dim=0`` and has no context weights at all.
    ``embedding`` may be None for "none" / "start_pose" (zeros of ``embedding_dim`` are used).
    """
    _check_variant(variant)
    start_pose = torch.as_tensor(np.asarray(start_pose, dtype=np.float32))
    if start_pose.ndim != 2 or start_pose.shape[1] != START_POSE_DIM:
        raise ValueError(f"start_pose must be (B, 7) position + quaternion, got shape {tuple(start_pose.shape)}")
    B = start_pose.shape[0]
    if embedding is None:
        if variant in ("embedding", "full"):
            raise ValueError(f"context variant {variant!r} needs an embedding, got None")
        embedding = torch.zeros(B, embedding_dim)
    embedding = torch.as_tensor(np.asarray(embedding, dtype=np.float32))
    if embedding.ndim != 2 or embedding.shape[0] != B:
        raise ValueError(f"embedding must be (B={B}, E), got shape {tuple(embedding.shape)}")
    if variant == "none":
        return torch.zeros(B, 0)
    keep_embedding = float(variant in ("embedding", "full"))
    keep_pose = float(variant in ("start_pose", "full"))
    return torch.cat([embedding * keep_embedding, start_pose * keep_pose], dim=1)  # (B, E + 7)


def _check_variant(variant: str) -> None:
    if variant not in CONTEXT_VARIANTS:
        raise ConfigError("context_variant", f"must be one of {CONTEXT_VARIANTS}, got {variant!r}")


def split_teacher_forcing(sequences: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, T, 10) -> inputs x_0..x_{T-2} and targets x_1..x_{T-1}, each (B, T-1, 10)."""
    return sequences[:, :-1], sequences[:, 1:]


@dataclass
class DecoderParams:
    """The predictive distribution Pr(x_{t+1} | y_t) for every step (Equation 3-2)."""

    gripper_logits: torch.Tensor  # (..., 3) open / close / hold, before the softmax
    trans: MixtureParams  # (..., M) components in 3-D
    rot: MixtureParams  # (..., N) components in 4-D


class TrajectoryDecoder(nn.Module):
    """RNN-MDN of thesis Figures 3-1 / 3-2 (see the module docstring)."""

    def __init__(self, config: TrajectoryDecoderConfig):
        super().__init__()
        self.config = config
        H = config.hidden_size
        # Layer 1 sees x_t and c; layer n > 1 sees x_t and h^{n-1}_t (skip connection from the input).
        sizes = [config.input_dim + config.context_dim] + [config.input_dim + H] * (config.num_layers - 1)
        self.lstms = nn.ModuleList(nn.LSTM(size, H, batch_first=True) for size in sizes)
        self.dropout = nn.Dropout(config.dropout)
        self.out_sizes = [
            3,
            mixture_output_size(config.n_mix_trans, 3),
            mixture_output_size(config.n_mix_rot, 4),
        ]
        self.head = nn.Linear(config.num_layers * H, sum(self.out_sizes))  # every layer -> output (Eq. 2-2)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    # -- the network -------------------------------------------------------------------------

    def _check_inputs(self, x: torch.Tensor, context: torch.Tensor | None) -> torch.Tensor | None:
        cfg = self.config
        if x.ndim != 3 or x.shape[-1] != cfg.input_dim:
            raise ValueError(f"decoder input must be (B, T, {cfg.input_dim}), got shape {tuple(x.shape)}")
        if cfg.context_dim == 0:
            if context is not None and context.numel() > 0:
                raise ValueError(f"this decoder has context_dim=0 but got a context of shape {tuple(context.shape)}")
            return None
        if context is None:
            raise ValueError(f"this decoder needs a context (B, {cfg.context_dim}), got None")
        if context.shape != (x.shape[0], cfg.context_dim):
            raise ValueError(f"context must be (B={x.shape[0]}, {cfg.context_dim}), got shape {tuple(context.shape)}")
        return context

    def run(
        self, x: torch.Tensor, context: torch.Tensor | None = None, state: LSTMState | None = None
    ) -> tuple[torch.Tensor, LSTMState]:
        """(B, T, 10) inputs -> raw head outputs (B, T, 128 at the defaults) and the final LSTM state."""
        context = self._check_inputs(x, context)
        B, T, _ = x.shape
        layer_in = x if context is None else torch.cat([x, context[:, None, :].expand(B, T, -1)], dim=-1)
        outputs, new_state = [], []
        for n, lstm in enumerate(self.lstms):
            h, hc = lstm(layer_in, None if state is None else state[n])  # (B, T, H)
            h = self.dropout(h)
            outputs.append(h)
            new_state.append(hc)
            layer_in = torch.cat([x, h], dim=-1)  # (B, T, 10 + H) for the next layer
        return self.head(torch.cat(outputs, dim=-1)), new_state

    def parse(self, raw: torch.Tensor, bias: float = 0.0) -> DecoderParams:
        """Raw head outputs (..., 128) -> :class:`DecoderParams`; ``bias`` as in Eqs. 3-17, 3-18."""
        cfg = self.config
        gripper, trans, rot = raw.split(self.out_sizes, dim=-1)
        return DecoderParams(
            gripper_logits=gripper,
            trans=parse_mixture(trans, cfg.n_mix_trans, 3, cfg.eps, bias),
            rot=parse_mixture(rot, cfg.n_mix_rot, 4, cfg.eps, bias),
        )

    def forward(
        self,
        x: torch.Tensor,
        context: torch.Tensor | None = None,
        targets: torch.Tensor | None = None,
        *,
        alpha: float | None = None,
        beta: float | None = None,
        gamma: float | None = None,
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor] | None]:
        """Teacher forcing: x = x_0..x_{T-2} (B, T-1, 10), targets = x_1..x_{T-1} (same shape).

        Returns the raw head outputs (B, T-1, 128; :meth:`parse` turns them into the predictive
        distributions) and, given targets, the loss of Equation 3-15
        ``alpha NLL_trans + beta NLL_rot + gamma NLL_gripper`` with each term. Normalisation:
        every term is the sum over time of Equation 3-13 divided by the number of predicted
        steps (T-1) and by the batch, i.e. the mean negative log-likelihood per predicted step
        (multiply by T-1 for the thesis's per-sequence value).
        """
        raw, _ = self.run(x, context)
        if targets is None:
            return raw, None
        if None in (alpha, beta, gamma):
            raise ValueError("a loss needs its weights alpha, beta and gamma (the params file's)")
        if targets.shape != x.shape:
            raise ValueError(f"targets must match the inputs' shape {tuple(x.shape)}, got {tuple(targets.shape)}")
        return raw, self.loss(raw, targets, alpha=alpha, beta=beta, gamma=gamma)

    def loss(
        self, raw: torch.Tensor, targets: torch.Tensor, *, alpha: float, beta: float, gamma: float
    ) -> dict[str, torch.Tensor]:
        """Equation 3-15 from the raw head outputs, as a mean per predicted step (see :meth:`forward`).

        On the CPU the mixtures' terms take the fused pass (:mod:`.mdn_loss`, the same values
        as the ``torch.distributions`` reference at a quarter of the cost); elsewhere the reference.
        """
        cfg = self.config
        gripper, trans, rot = raw.split(self.out_sizes, dim=-1)
        if raw.device.type == "cpu":
            nll_trans = fused_mixture_nll(trans, targets[..., TRANS], cfg.n_mix_trans, 3, cfg.eps)
            nll_rot = fused_mixture_nll(rot, targets[..., ROT], cfg.n_mix_rot, 4, cfg.eps)
        else:
            nll_trans = mixture_nll(parse_mixture(trans, cfg.n_mix_trans, 3, cfg.eps), targets[..., TRANS])
            nll_rot = mixture_nll(parse_mixture(rot, cfg.n_mix_rot, 4, cfg.eps), targets[..., ROT])
        nll_trans, nll_rot = nll_trans.mean(), nll_rot.mean()  # Eq. 3-9, 3-10
        gripper_target = targets[..., GRIPPER].argmax(dim=-1)  # one-hot -> class index
        nll_gripper = F.cross_entropy(gripper.flatten(0, -2), gripper_target.flatten())  # Eq. 3-11
        total = alpha * nll_trans + beta * nll_rot + gamma * nll_gripper
        return {"loss": total, "nll_trans": nll_trans, "nll_rot": nll_rot, "nll_gripper": nll_gripper}


# Saved as plain tensors and the config's fields (loaded with weights_only=True, never pickle).
def save_decoder(model: TrajectoryDecoder, path: str | Path) -> None:
    save_torch({"config": asdict(model.config), "state_dict": model.state_dict()}, path)


def load_decoder(path: str | Path) -> TrajectoryDecoder:
    blob = load_torch(path, keys=("config", "state_dict"), stage="train_decoder")
    with reading(path, "train_decoder", also=MODEL_MISMATCH):  # a config or weights of another model
        model = TrajectoryDecoder(TrajectoryDecoderConfig(**blob["config"]))
        model.load_state_dict(blob["state_dict"])
    return model.eval()
