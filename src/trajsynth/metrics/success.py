"""Task success: did the answer reach the part the way the expert did?

DTW-MT alone cannot tell a useful trajectory from one that does nothing near the part (see
:mod:`trajsynth.metrics.dtw` on the published weights), so the headline reports, beside its
expert-weighted DTW-MT, the share of answers that

- reach the expert's interaction pose (its waypoint closest to the part): the answer's own
  interaction pose within ``SUCCESS_TRANSLATION_CM`` and ``SUCCESS_ROTATION_DEG`` of it, and
- follow the expert's trajectory: expert-weighted DTW-MT below ``SUCCESS_DTW_MT``.

The thresholds were fixed before any fold was scored with them: 5 cm is about a gripper's
half-opening, 30 degrees the largest tilt at which a handle or button is still met square, and
10 is Robobarista's accuracy threshold on DTW-MT (Sung et al.), here on the expert-weighted
version. Standing still or hovering never reaches the interaction pose, whatever its DTW-MT.
"""

from __future__ import annotations

import numpy as np

SUCCESS_TRANSLATION_CM = 5.0
SUCCESS_ROTATION_DEG = 30.0
SUCCESS_DTW_MT = 10.0
# The inclusive bounds allow this much float noise: two orientations 30 degrees apart measure
# 30.000000000000036 degrees through arccos, and must pass as exactly 30.
EDGE_SLACK = 1e-9


def success(translation_cm, rotation_deg, dtw_mt_expert) -> np.ndarray:
    """Boolean array: interaction pose within both thresholds (inclusive, up to ``EDGE_SLACK``) and expert-weighted
    DTW-MT strictly below its threshold (as Robobarista's accuracy); arguments broadcast."""
    return (
        (np.asarray(translation_cm) <= SUCCESS_TRANSLATION_CM + EDGE_SLACK)
        & (np.asarray(rotation_deg) <= SUCCESS_ROTATION_DEG + EDGE_SLACK)
        & (np.asarray(dtw_mt_expert) < SUCCESS_DTW_MT)
    )
