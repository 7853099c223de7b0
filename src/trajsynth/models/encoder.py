"""The Deep Multimodal Embedding (DME) encoder of thesis Chapter 4 (after Sung et al.).

Two feed-forward networks project into one M-dimensional space (Section 4-2, Figure 4-1):

- the pair network Phi_{P,L}(p, l): point-cloud grid -> h_{1,p} (150) and bag-of-words
  -> h_{1,l} (175), concatenated -> h_{2,p,l} (100) -> M;
- the demonstration network Phi_tau(tau): the 15 x 10 trajectory, flattened to 150
  -> h_{1,tau} (100) -> h_{2,tau} (75) -> M.

Similarity is the dot product, sim(a, b) = a . b (Section 4-3). The embedding layers are
linear: the hinge margins are DTW-MT values of 10 to 40, so similarities must be free to
take any sign and size. There is no batch normalisation: Section 4-4 found that it lets the
same trajectory get different embeddings in different batches and so "cheat" the loss.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

from ..config.schema import EncoderConfig
from ..data.records import GRIPPER_STATES
from ..data.records import N_FEATURES as WAYPOINT_FEATURES  # [open, close, hold, tx, ty, tz, qx, qy, qz, qw]
from ..errors import ConfigError
from ..io import MODEL_MISMATCH, load_torch, reading, save_torch

GRIPPER_FEATURES = len(GRIPPER_STATES)  # the one-hot gripper status comes first in every waypoint

# The layer of each name in the schema's ACTIVATIONS (the allowed values of encoder.activation).
ACTIVATION_LAYERS = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "sigmoid": nn.Sigmoid,
    "leaky_relu": nn.LeakyReLU,
    "elu": nn.ELU,
}


@dataclass
class DMEEncoderConfig:
    # Input sizes are properties of the data, not constants: the real export has a
    # 1000-value grid and a 250-slot vocabulary, the thesis 2000 and 230.
    pc_dim: int
    lang_dim: int
    # Layer widths h_{1,p}, h_{1,l}, h_{2,p,l}, h_{1,tau}, h_{2,tau} of Section 4-2 (as in [3]) and M,
    # the size of the shared feature space (the thesis's context vectors are 25-d, Section 5-5-1).
    # They come from params.yaml (encoder.*), their ranges from the config schema: one home.
    h_pc: int
    h_lang: int
    h_pair: int
    h_traj1: int
    h_traj2: int
    embed_dim: int
    # The thesis does not name the hidden activation; ReLU (params.yaml) is the usual choice for [3].
    activation: str
    # 15 waypoints x 10 features (Section 4-1-3); any multiple of 10 works.
    traj_dim: int = 150
    # The thesis uses none; kept as an option against the train/test gap of Figure 4-3.
    dropout: float = 0.0
    # z-normalise the pose channels (translation, quaternion) of the trajectory input with
    # statistics of the training demonstrations (set by `fit_traj_normalisation`); the
    # one-hot gripper channels stay as they are. In the real export positions (metres) have
    # a std of 4-7 cm against about 0.45 for the 0/1 gripper features and 0.25-0.37 for the
    # quaternion, so raw inputs would let the first layer barely see where the gripper is.
    # False feeds the raw 15 x 10 values, as the thesis does.
    normalise_traj: bool = True

    def __post_init__(self) -> None:
        for key in ("pc_dim", "lang_dim", "traj_dim", "h_pc", "h_lang", "h_pair", "h_traj1", "h_traj2", "embed_dim"):
            value = getattr(self, key)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise ConfigError(key, f"must be a positive integer, got {value!r}")
        if self.traj_dim % WAYPOINT_FEATURES:
            raise ConfigError(
                "traj_dim", f"must be a multiple of {WAYPOINT_FEATURES} (waypoints x features), got {self.traj_dim}"
            )
        if self.activation not in ACTIVATION_LAYERS:
            raise ConfigError("activation", f"unknown {self.activation!r}; choose one of {sorted(ACTIVATION_LAYERS)}")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError("dropout", f"must be in [0, 1), got {self.dropout}")

    def to_dict(self) -> dict:
        return asdict(self)


def encoder_config(sizes: EncoderConfig, *, pc_dim: int, lang_dim: int, traj_dim: int) -> DMEEncoderConfig:
    """The DME the params file's ``encoder`` section describes, for inputs of these sizes (the
    data's: a processed dataset's grid, vocabulary and 15-waypoint trajectory widths)."""
    return DMEEncoderConfig(pc_dim=pc_dim, lang_dim=lang_dim, traj_dim=traj_dim, **asdict(sizes))


def _hidden(n_in: int, n_out: int, config: DMEEncoderConfig) -> nn.Sequential:
    """Linear -> activation (-> dropout): one hidden layer of Figure 4-1."""
    layers: list[nn.Module] = [nn.Linear(n_in, n_out), ACTIVATION_LAYERS[config.activation]()]
    if config.dropout > 0:
        layers.append(nn.Dropout(config.dropout))
    return nn.Sequential(*layers)


class DMEEncoder(nn.Module):
    """Phi_{P,L} and Phi_tau of Section 4-2; `forward` gives both embeddings."""

    def __init__(self, config: DMEEncoderConfig):
        super().__init__()
        self.config = config
        # pair network Phi_{P,L}
        self.pc_layer = _hidden(config.pc_dim, config.h_pc, config)  # h_{1,p}
        self.lang_layer = _hidden(config.lang_dim, config.h_lang, config)  # h_{1,l}
        self.pair_layer = _hidden(config.h_pc + config.h_lang, config.h_pair, config)  # h_{2,p,l}
        self.pair_out = nn.Linear(config.h_pair, config.embed_dim)
        # demonstration network Phi_tau
        self.traj_layers = nn.Sequential(
            _hidden(config.traj_dim, config.h_traj1, config),  # h_{1,tau}
            _hidden(config.h_traj1, config.h_traj2, config),  # h_{2,tau}
        )
        self.traj_out = nn.Linear(config.h_traj2, config.embed_dim)
        # Per-channel normalisation of the trajectory input; identity until fitted. Buffers,
        # so a saved model carries the statistics it was trained with.
        self.register_buffer("traj_mean", torch.zeros(WAYPOINT_FEATURES))
        self.register_buffer("traj_std", torch.ones(WAYPOINT_FEATURES))

    @property
    def n_waypoints(self) -> int:
        return self.config.traj_dim // WAYPOINT_FEATURES

    @torch.no_grad()
    def fit_traj_normalisation(self, traj: np.ndarray | torch.Tensor) -> None:
        """Set the pose channels' mean / std from training trajectories (D, T, 10).

        Statistics are pooled over waypoints (one mean per channel, so the waypoint
        structure is kept); the gripper one-hot channels keep mean 0, std 1. A floor on
        the std keeps a channel that barely varies from being blown up.
        """
        x = torch.as_tensor(np.asarray(traj), dtype=torch.float64).reshape(-1, WAYPOINT_FEATURES)  # (D*T, 10)
        if x.shape[0] == 0:
            raise ValueError("fit_traj_normalisation: no trajectories given")
        mean = torch.zeros(WAYPOINT_FEATURES, dtype=torch.float64)
        std = torch.ones(WAYPOINT_FEATURES, dtype=torch.float64)
        mean[GRIPPER_FEATURES:] = x[:, GRIPPER_FEATURES:].mean(0)
        std[GRIPPER_FEATURES:] = x[:, GRIPPER_FEATURES:].std(0, correction=0).clamp_min(1e-3)
        self.traj_mean.copy_(mean)
        self.traj_std.copy_(std)

    def embed_pairs(self, pc: torch.Tensor, bow: torch.Tensor) -> torch.Tensor:
        """Phi_{P,L}(p, l): point-cloud grids (B, G) and bags-of-words (B, V) -> (B, M)."""
        if pc.ndim != 2 or pc.shape[1] != self.config.pc_dim:
            raise ValueError(f"embed_pairs: point-clouds must be (B, {self.config.pc_dim}), got {tuple(pc.shape)}")
        if bow.ndim != 2 or bow.shape[1] != self.config.lang_dim or bow.shape[0] != pc.shape[0]:
            raise ValueError(
                f"embed_pairs: bags-of-words must be ({pc.shape[0]}, {self.config.lang_dim}), got {tuple(bow.shape)}"
            )
        h = torch.cat([self.pc_layer(pc), self.lang_layer(bow)], dim=1)  # (B, h_pc + h_lang)
        return self.pair_out(self.pair_layer(h))  # (B, M)

    def embed_trajs(self, traj: torch.Tensor) -> torch.Tensor:
        """Phi_tau(tau): trajectories (B, T, 10) or flattened (B, T*10) -> (B, M)."""
        if traj.ndim == 2:
            traj = traj.reshape(traj.shape[0], -1, WAYPOINT_FEATURES)
        if traj.ndim != 3 or traj.shape[1:] != (self.n_waypoints, WAYPOINT_FEATURES):
            raise ValueError(
                f"embed_trajs: trajectories must be (B, {self.n_waypoints}, {WAYPOINT_FEATURES}) "
                f"or (B, {self.config.traj_dim}), got {tuple(traj.shape)}"
            )
        if self.config.normalise_traj:
            traj = (traj - self.traj_mean) / self.traj_std  # (B, T, 10)
        h = self.traj_layers(traj.flatten(1))  # (B, h_traj2)
        return self.traj_out(h)  # (B, M)

    def forward(self, pc: torch.Tensor, bow: torch.Tensor, traj: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Both embeddings: pairs (B, M) and trajectories (D, M); B and D may differ."""
        return self.embed_pairs(pc, bow), self.embed_trajs(traj)

    @staticmethod
    def similarity(pair_emb: torch.Tensor, traj_emb: torch.Tensor) -> torch.Tensor:
        """sim(a, b) = a . b for every pair against every trajectory: (B, M), (D, M) -> (B, D)."""
        return pair_emb @ traj_emb.T


# Saved as plain tensors and the config's fields (loaded with weights_only=True, never pickle).
def save_encoder(model: DMEEncoder, path: str | Path) -> None:
    save_torch({"config": model.config.to_dict(), "state_dict": model.state_dict()}, path)


def load_encoder(path: str | Path) -> DMEEncoder:
    blob = load_torch(path, keys=("config", "state_dict"), stage="train_encoder")
    with reading(path, "train_encoder", also=MODEL_MISMATCH):  # a config or weights of another model
        model = DMEEncoder(DMEEncoderConfig(**blob["config"]))
        model.load_state_dict(blob["state_dict"])
    return model.eval()
