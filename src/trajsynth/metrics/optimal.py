"""The optimal demonstration of a pair, tau*_i of thesis Section 4-3 ("a good demonstration").

The DME's constraints are built around it (training) and every evaluation scores against it
as the pair's expert, so both read it from here. DTW-MT comes in as a precomputed (D, D)
matrix over all demonstrations of the dataset: ``Delta(tau_a, tau_b) = dtw[a, b]``.
"""

from __future__ import annotations

import numpy as np


def validate_dtw_matrix(dtw: np.ndarray, n_demos: int) -> np.ndarray:
    """``dtw`` as float64 if it is the (n_demos, n_demos) matrix of finite DTW-MT values >= 0."""
    dtw = np.asarray(dtw, dtype=np.float64)
    if dtw.shape != (n_demos, n_demos):
        raise ValueError(f"dtw must be ({n_demos}, {n_demos}), one row per demonstration, got {dtw.shape}")
    bad = np.argwhere(~np.isfinite(dtw) | (dtw < 0))
    if bad.size:
        a, b = bad[0]
        raise ValueError(f"dtw[{a}, {b}] = {dtw[a, b]}: DTW-MT must be finite and >= 0")
    return dtw


def optimal_demos(
    dtw: np.ndarray, demo_pair: np.ndarray, pair_idx: np.ndarray, demo_idx: np.ndarray | None = None
) -> np.ndarray:
    """tau*_i of Section 4-3 for every pair in ``pair_idx``: dataset demo indices (n,), -1 if none.

    Among the pair's demonstrations (restricted to ``demo_idx`` when given) the one with the
    smallest mean DTW-MT to the pair's other demonstrations; a pair with one demonstration
    gets that one; ties go to the lower demo index.
    """
    demo_pair = np.asarray(demo_pair)
    dtw = validate_dtw_matrix(dtw, len(demo_pair))
    candidates = np.arange(len(demo_pair)) if demo_idx is None else np.asarray(demo_idx)
    out = np.full(len(pair_idx), -1, dtype=np.int64)
    for row, pair in enumerate(np.asarray(pair_idx)):
        own = candidates[demo_pair[candidates] == pair]  # (n,)
        if own.size:
            # the sum over the pair's other demos ranks like the mean: every demo has n - 1 others
            spread = dtw[np.ix_(own, own)].sum(1) - np.diag(dtw[np.ix_(own, own)])
            out[row] = own[np.argmin(spread)]
    return out
