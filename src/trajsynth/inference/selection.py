"""Minimum-Bayes-risk selection: of a set of candidate trajectories, the one a set of
references agrees with most.

Scoring every sample of a generator averages its own variance into its score, but a user gets
one trajectory. MBR decoding returns the candidate with the smallest expected DTW-MT to the
references, ``argmin_c sum_r w_r DTW-MT(c, r)``: with the candidates as their own references
(``self``) the medoid of the samples, with retrieved demonstrations as references (``pool``)
the candidate closest to what similar pairs' people did. Only the candidates and references
are read, never an expert.

The risk is the headline metric, DTW-MT with the reference's weights (``SELECTION_WEIGHTING``):
under the published weights, the candidate far from the part has the smallest expected cost to
anything, so MBR picked trajectories that stay away (the first version's generator did).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..metrics import dtw_mt_matrix

SELECTION_WEIGHTING = "expert"  # each reference plays the expert: the risk a headline score would give


def risk_matrix(candidates, references=None) -> np.ndarray:
    """(C, R) DTW-MT of every candidate against every reference (default: the candidates), with
    the reference's weights: the risk MBR and the pool medoid minimise."""
    refs = candidates if references is None else references
    return dtw_mt_matrix(list(candidates), list(refs), weighting=SELECTION_WEIGHTING, progress=False)


def mbr_index(candidates: np.ndarray, references: np.ndarray | None = None, weights: np.ndarray | None = None) -> int:
    """Row of ``candidates`` (C, T, 10) with the smallest weighted sum of DTW-MT to
    ``references`` (R, T', 10; default: the candidates themselves); ``weights`` (R,) default
    uniform. The first such row on ties."""
    candidates = np.asarray(candidates, dtype=np.float64)
    refs = candidates if references is None else np.asarray(references, dtype=np.float64)
    if len(candidates) == 0 or len(refs) == 0:
        raise ValueError(f"MBR selection needs candidates and references, got {len(candidates)} and {len(refs)}")
    w = np.ones(len(refs)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (len(refs),):
        raise ValueError(f"MBR weights: need one per reference ({len(refs)}), got shape {w.shape}")
    d = risk_matrix(candidates, refs)  # (C, R), as the scores: candidate first; zero diagonal for self
    return int(np.argmin(d @ w))


def mbr_select(
    candidate_sets: Sequence[np.ndarray],
    reference_sets: Sequence[np.ndarray] | None = None,
    weight_sets: Sequence[np.ndarray] | None = None,
) -> np.ndarray:
    """One trajectory per pair: (n, T, 10) from n candidate sets (each (C, T, 10)), each against
    its own references and weights (default: its candidates, uniform)."""
    n = len(candidate_sets)
    refs = [None] * n if reference_sets is None else reference_sets
    weights = [None] * n if weight_sets is None else weight_sets
    if len(refs) != n or len(weights) != n:
        raise ValueError(f"MBR: {n} candidate sets but {len(refs)} reference and {len(weights)} weight sets")
    return np.stack([np.asarray(c)[mbr_index(c, r, w)] for c, r, w in zip(candidate_sets, refs, weights)])
