"""Metrics: DTW-MT (dtw.py), the optimal demonstration it picks (optimal.py), the interaction-pose
errors and success (interaction.py, success.py) and the thesis's other measures (trajectory_stats.py)."""

from .dtw import (
    ALPHA_R,
    ALPHA_T,
    BETA,
    GAMMA,
    VARIANTS,
    WEIGHTINGS,
    dtw_mt,
    dtw_mt_matrix,
    dtw_mt_reference,
    rotation_angle,
    validate_trajectory,
)
from .optimal import optimal_demos, validate_dtw_matrix
from .trajectory_stats import (
    ACCURACY_THRESHOLD_GENERATED,
    ACCURACY_THRESHOLD_TEACHER_FORCED,
    accuracy,
    gripper_share_difference,
    gripper_shares,
    gripper_transitions,
    total_rotation,
    total_translation,
    trajectory_table,
    translation_rmse,
)

__all__ = [
    "ALPHA_T",
    "ALPHA_R",
    "BETA",
    "GAMMA",
    "VARIANTS",
    "WEIGHTINGS",
    "ACCURACY_THRESHOLD_TEACHER_FORCED",
    "ACCURACY_THRESHOLD_GENERATED",
    "dtw_mt",
    "dtw_mt_matrix",
    "dtw_mt_reference",
    "rotation_angle",
    "validate_trajectory",
    "optimal_demos",
    "validate_dtw_matrix",
    "accuracy",
    "translation_rmse",
    "gripper_shares",
    "gripper_transitions",
    "total_translation",
    "total_rotation",
    "gripper_share_difference",
    "trajectory_table",
]
