"""A fold of the cross-validated evaluation: its pairs, its demonstrations (copies of held-out
demonstrations left out) and its settings."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config.schema import EvaluateConfig, FlowEvalConfig, TrainDecoderConfig, TrainEncoderConfig
from ..data.copies import copies_of
from ..inference.decoding import Decoding
from ..metrics import optimal_demos
from ..models.decoder import TrajectoryDecoderConfig
from ..models.encoder import DMEEncoderConfig


@dataclass
class FoldSplit:
    fold: int
    train_pairs: np.ndarray
    val_pairs: np.ndarray
    test_pairs: np.ndarray
    # (D,) copy-set label of every demonstration (trajsynth.data.copies); None: no copies
    copy_labels: np.ndarray | None = None


def fold_demos(demo_pair: np.ndarray, split: FoldSplit) -> tuple[np.ndarray, np.ndarray]:
    """(training, validation) demonstration ids of the fold: the demonstrations of its training
    and validation pairs, less every copy of a demonstration held out from them (training loses
    the copies of validation and test demonstrations, validation those of test ones)."""
    train = demos_of(demo_pair, split.train_pairs)
    val = demos_of(demo_pair, split.val_pairs)
    if split.copy_labels is None:
        return train, val
    test = demos_of(demo_pair, split.test_pairs)
    val = np.setdiff1d(val, copies_of(split.copy_labels, test))
    train = np.setdiff1d(train, copies_of(split.copy_labels, np.concatenate([val, test])))
    return train, val


@dataclass
class FoldSettings:
    """What a fold trains and how it chooses: the ``evaluate`` section of the params file as it
    is, the models the fold builds, and the fold's own seed and device."""

    evaluate: EvaluateConfig
    encoder: DMEEncoderConfig
    encoder_training: TrainEncoderConfig  # iterations = evaluate.encoder_iterations, the most a fold may run
    decoder: TrajectoryDecoderConfig  # context_dim is set per variant
    decoder_training: TrainDecoderConfig  # epochs = evaluate.max_epochs, the most a fold may run
    loss_weights: tuple[float, float, float]  # alpha, beta, gamma of Equation 3-15
    seed: int  # each fold's training is its own stochastic draw
    device: str  # where the fold's models train (a torch device name); they are scored on the CPU

    @property
    def pool_grid(self) -> list[tuple[int, float]]:
        """(pool_pairs, pool_temperature) candidates: each fold keeps the one its validation pairs
        score best with raw_pool_mbr (empty: evaluate.pool_pairs and pool_temperature, fixed)."""
        e = self.evaluate
        return [(int(p), float(t)) for p in e.pool_pairs_grid for t in e.pool_temperature_grid]

    @property
    def decodings(self) -> list[Decoding]:
        """The extra answers of every decoder variant (evaluate.decodings)."""
        return [Decoding(d.name, d.start, d.selection, d.n_candidates) for d in self.evaluate.decodings]

    @property
    def flow(self) -> FlowEvalConfig | None:
        """evaluate.flow when the fold also trains the whole-trajectory flow (rows flow_*), else None."""
        return self.evaluate.flow if self.evaluate.flow.enabled else None

    def with_pool(self, pool_pairs: int, pool_temperature: float) -> FoldSettings:
        """These settings with the retrieved pool's size and temperature replaced (a fold's choice)."""
        evaluate = dataclasses.replace(self.evaluate, pool_pairs=pool_pairs, pool_temperature=pool_temperature)
        return dataclasses.replace(self, evaluate=evaluate)


def demos_of(demo_pair: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.isin(demo_pair, pairs))


def optimal_among(dtw15: np.ndarray, demo_pair: np.ndarray, pairs: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """The optimal demonstration of each pair among ``candidates`` (dataset demo ids), reading
    only the candidates' block of the DTW-MT matrix."""
    candidates = np.asarray(candidates)
    local = optimal_demos(dtw15[np.ix_(candidates, candidates)], demo_pair[candidates], pairs)
    return np.where(local >= 0, candidates[np.maximum(local, 0)], -1)


def experts_with_copy(copy_labels: np.ndarray | None, experts: np.ndarray, demos: np.ndarray) -> int:
    """How many of ``experts`` have a copy (same copy set) among ``demos``."""
    if copy_labels is None:
        return 0
    return int(np.isin(copy_labels[np.asarray(experts, dtype=int)], copy_labels[np.asarray(demos, dtype=int)]).sum())


def prefixed(log: Callable | None, prefix: str) -> Callable | None:
    if log is None:
        return None
    return lambda metrics, step: log({f"{prefix}/{k}": v for k, v in metrics.items()}, step)
