"""How a trained generator answers a pair: where it starts and which of its samples it returns.

The thesis scores every sample (``selection: none``, the reproduced baseline). The other
decodings aim at the metric (evaluate.decodings in params.yaml; each a row
``rnn_mdn_<variant>_<name>`` of the headline table, its bias chosen on validation):

- ``start``: ``nn`` starts from the DME nearest neighbour's first waypoint (the fair
  protocol's start), ``pool`` from the first waypoint of the retrieved pool's MBR pick
  (``raw_pool_mbr``): a start pose predicted by retrieval instead of borrowed from a weaker one.
- ``selection``: ``none`` returns all ``n_candidates`` samples (scored as a set), ``self`` the
  sample with the smallest mean DTW-MT to the other samples (minimum Bayes risk), ``pool`` the
  sample with the smallest weighted DTW-MT to the retrieved pool's demonstrations.

Nothing here reads an expert: the start, the samples and the pool come from the pair's point
cloud and instruction and the training data (under the thesis protocol the caller passes the
expert's start pose, as for every other method).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config.schema import SELECTIONS, STARTS
from ..data.records import GRIPPER, POSE
from .selection import mbr_select


@dataclass(frozen=True)
class Decoding:
    name: str
    start: str = "nn"
    selection: str = "none"
    n_candidates: int = 10  # samples drawn per pair; MBR returns one of them

    def __post_init__(self) -> None:
        if self.start not in STARTS:
            raise ValueError(f"decoding {self.name!r}: start must be one of {STARTS}, got {self.start!r}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"decoding {self.name!r}: selection must be one of {SELECTIONS}, got {self.selection!r}")
        if self.n_candidates < 1:
            raise ValueError(f"decoding {self.name!r}: n_candidates must be >= 1, got {self.n_candidates}")


def decode(
    gen,
    decoding: Decoding,
    pair_emb: np.ndarray,
    start: np.ndarray,
    pool_trajs: Sequence[np.ndarray],
    pool_weights: Sequence[np.ndarray],
    *,
    bias: float,
    seed: int,
    **guide,
) -> np.ndarray:
    """Answers of ``gen`` for n pairs from their start waypoints ``start`` (n, 10): (n, S, T, 10)
    samples for ``selection: none``, else one (n, T, 10) trajectory per pair. ``pool_trajs`` /
    ``pool_weights``: each pair's retrieved demonstrations (R_i, T, 10) and weights (R_i,);
    ``guide=`` (n, T, 10) for a guided generator."""
    first = np.argmax(start[:, GRIPPER], axis=1)
    samples = gen.generate(
        pair_emb, start[:, POSE], first, n_samples=decoding.n_candidates, bias=bias, seed=seed, **guide
    )
    return _select(samples, decoding, pool_trajs, pool_weights)


def _select(samples: np.ndarray, decoding: Decoding, pool_trajs, pool_weights) -> np.ndarray:
    """(n, S, T, 10) samples -> what ``decoding.selection`` returns of them."""
    if decoding.selection == "none":
        return samples
    if decoding.selection == "self":
        return mbr_select(list(samples))
    return mbr_select(list(samples), pool_trajs, pool_weights)


def decode_many(
    gen,
    decodings: Sequence[tuple[str, Decoding, float]],
    pair_emb: np.ndarray,
    starts: dict[str, np.ndarray],
    pool_trajs: Sequence[np.ndarray],
    pool_weights: Sequence[np.ndarray],
    *,
    seed: int,
    **guide,
) -> dict[str, np.ndarray]:
    """Every ``(name, decoding, bias)``'s answers (as :func:`decode`), drawing once per start
    and bias: a decoding of n candidates reads the first n of the most any decoding of its
    group needs. Each sample is an independent draw, so the first n are a draw of n; what the
    decodings of one group share is only which draws they see (the samples are the evaluation's
    largest cost). ``starts`` maps :data:`STARTS` to (n, 10) start waypoints; two
    starts with equal waypoints (the thesis protocol's) are one group."""
    canonical = {}
    for name in starts:
        canonical[name] = next(k for k in starts if np.array_equal(starts[k], starts[name]))
    groups: dict[tuple[str, float], list[tuple[str, Decoding]]] = {}
    for name, d, bias in decodings:
        groups.setdefault((canonical[d.start], float(bias)), []).append((name, d))
    out = {}
    for g, ((start_name, bias), members) in enumerate(groups.items()):
        start = starts[start_name]
        first = np.argmax(start[:, GRIPPER], axis=1)
        n = max(d.n_candidates for _, d in members)
        samples = gen.generate(pair_emb, start[:, POSE], first, n_samples=n, bias=bias, seed=seed + g, **guide)
        for name, d in members:
            out[name] = _select(samples[:, : d.n_candidates], d, pool_trajs, pool_weights)
    return {name: out[name] for name, _, _ in decodings}  # in the order asked
