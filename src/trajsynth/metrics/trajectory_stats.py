"""The thesis's other evaluation metrics: accuracy, translation RMSE, per-trajectory statistics.

Naming: a *share* is a fraction in [0, 1] (Table 5-5 reports shares), a *pct* is a percentage in
[0, 100] (Table 5-1 reports percentages).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..data.records import GRIPPER, GRIPPER_STATES, POSITION, QUATERNION
from .dtw import rotation_angle, validate_trajectory

# Accuracy thresholds on DTW-MT (thesis Section 5-3).
ACCURACY_THRESHOLD_TEACHER_FORCED = 2.0  # teacher-forced next-step predictions (Figure 5-19)
ACCURACY_THRESHOLD_GENERATED = 10.0  # generated or retrieved trajectories (Tables 5-3, 5-4; DME)


def accuracy(dtw_values, threshold: float) -> float:
    """Share (a fraction in [0, 1], not a percentage) of DTW-MT values strictly below ``threshold``.

    Thesis Section 5-3: 2 for teacher-forced predictions (ACCURACY_THRESHOLD_TEACHER_FORCED),
    10 for generated or retrieved trajectories (ACCURACY_THRESHOLD_GENERATED).
    """
    values = np.asarray(dtw_values, dtype=np.float64).ravel()
    if values.size == 0:
        raise ValueError("accuracy: no DTW-MT values given")
    if not np.isfinite(values).all():
        k = int(np.flatnonzero(~np.isfinite(values))[0])
        raise ValueError(f"accuracy: DTW-MT value {k} is not finite: {values[k]}")
    if not np.isfinite(threshold):
        raise ValueError(f"accuracy: threshold must be finite, got {threshold}")
    return float(np.mean(values < threshold))


def translation_rmse(predicted, target, mask=None, *, per_coordinate: bool = False) -> float:
    """Root-mean-squared error of predicted translations (thesis Section 5-3, Figures 5-4 and 5-18).

    ``predicted`` and ``target`` have one shape (..., 3) or (..., 10); with 10 columns the
    translation is taken from columns 3:6 (the layout of trajectories and of ``to_offsets``),
    and gripper and rotation are ignored, as in the thesis. Every position of the leading
    shape (...) is one predicted step; ``mask`` (boolean, that leading shape) keeps only the
    steps where it is True (e.g. drop step 0, which teacher forcing does not predict, or
    padding). With S the kept steps:

        RMSE = sqrt( sum_{s in S} |pred_s - target_s|^2 / |S| )        (metres)

    i.e. the Euclidean error of a step, squared, averaged over the predicted steps, rooted.
    ``per_coordinate=True`` averages over the 3 * |S| coordinates instead (RMSE / sqrt(3)).

    Positions or offsets give the same number under teacher forcing: the prediction of
    p_{t+1} is p_t + predicted offset, so its error equals the offset's error.
    """
    pred = np.asarray(predicted, dtype=np.float64)
    true = np.asarray(target, dtype=np.float64)
    if pred.shape != true.shape:
        raise ValueError(f"translation_rmse: predicted shape {pred.shape} != target shape {true.shape}")
    if pred.ndim == 0 or pred.shape[-1] not in (3, 10):
        raise ValueError(f"translation_rmse: expected shape (..., 3) or (..., 10), got {pred.shape}")
    if pred.shape[-1] == 10:
        pred, true = pred[..., POSITION], true[..., POSITION]
    squared = np.sum((pred - true) ** 2, axis=-1)  # (...) squared Euclidean error per step
    if mask is not None:
        keep = np.asarray(mask)
        if keep.dtype != bool:
            raise ValueError(f"translation_rmse: mask must be boolean, got dtype {keep.dtype}")
        if keep.shape != squared.shape:
            raise ValueError(f"translation_rmse: mask shape {keep.shape} != steps shape {squared.shape}")
        squared = squared[keep]
    squared = squared.ravel()
    if squared.size == 0:
        raise ValueError("translation_rmse: no predicted steps (empty input or all-False mask)")
    if not np.isfinite(squared).all():
        raise ValueError("translation_rmse: predicted or target translations contain NaN or infinite values")
    mean = squared.mean() / (3.0 if per_coordinate else 1.0)
    return float(np.sqrt(mean))


def gripper_shares(traj) -> tuple[float, float, float]:
    """Fractions of waypoints with the gripper open, closed, holding (sum 1). Table 5-1 / 5-5."""
    share = _shares_named(traj, "trajectory")
    return float(share[0]), float(share[1]), float(share[2])


def gripper_transitions(traj) -> int:
    """Number of waypoints whose gripper status differs from the previous one (Table 5-1)."""
    return _transitions(_gripper_status(validate_trajectory(traj)))


def total_translation(traj) -> float:
    """Path length in metres: sum over t of |p_{t+1} - p_t| (Table 5-2)."""
    return _path_length(validate_trajectory(traj))


def total_rotation(traj) -> float:
    """Sum in radians of the rotation angles between consecutive orientations (Table 5-2).

    Each angle is that of q_{t+1} * q_t^-1, in [0, pi] (q and -q are one orientation).
    """
    return _rotation_sum(validate_trajectory(traj))


def gripper_share_difference(trajs, experts) -> np.ndarray:
    """(3,) mean over cases of |share(traj) - share(expert)| for open, close, hold (Table 5-5).

    ``trajs[k]`` (generated or retrieved) is compared with ``experts[k]``; the shares are
    fractions, so the result lies in [0, 1]. ``trajs`` may be an (n, S, T, 10) array of S
    samples (or draws) per pair: each is a case compared with its pair's expert.
    """
    if getattr(trajs, "ndim", None) == 4:  # (n, S, T, 10) -> n * S cases, pair-major like the repeated experts
        experts = np.repeat(np.asarray(experts), trajs.shape[1], axis=0)
        trajs = np.concatenate(list(trajs))
    trajs, experts = list(trajs), list(experts)
    if len(trajs) != len(experts):
        raise ValueError(f"gripper_share_difference: {len(trajs)} trajectories but {len(experts)} experts")
    if not trajs:
        raise ValueError("gripper_share_difference: no trajectories given")
    diffs = [
        np.abs(_shares_named(t, f"trajectory {k} (trajs[{k}])") - _shares_named(e, f"trajectory {k} (experts[{k}])"))
        for k, (t, e) in enumerate(zip(trajs, experts))
    ]
    return np.mean(diffs, axis=0)


def trajectory_table(trajs) -> pd.DataFrame:
    """One row per trajectory, for Tables 5-1 and 5-2 (group by ``initial_gripper`` to average).

    Columns: ``initial_gripper`` ("open" / "close" / "hold", the first waypoint's status),
    ``pct_open``, ``pct_close``, ``pct_hold`` (percent of waypoints, 0..100), ``transitions``
    (gripper changes), ``translation_m`` (total translation, metres), ``rotation_rad`` (total
    rotation, radians). ``trajs``: a sequence of (n_k, 10) arrays or one (K, n, 10) array.
    Each column is computed by the same helper as the single-trajectory function of its name.
    """
    rows = []
    for k, traj in enumerate(trajs):
        traj = validate_trajectory(traj, f"trajectory {k} (trajs[{k}])")
        status = _gripper_status(traj)
        pct = 100.0 * _status_counts(status) / len(traj)
        rows.append(
            {
                "initial_gripper": GRIPPER_STATES[status[0]],
                "pct_open": pct[0],
                "pct_close": pct[1],
                "pct_hold": pct[2],
                "transitions": _transitions(status),
                "translation_m": _path_length(traj),
                "rotation_rad": _rotation_sum(traj),
            }
        )
    columns = ["initial_gripper", "pct_open", "pct_close", "pct_hold", "transitions", "translation_m", "rotation_rad"]
    return pd.DataFrame(rows, columns=columns)


# Helpers on a validated (n, 10) trajectory, shared by the single-trajectory functions and the table.


def _gripper_status(traj: np.ndarray) -> np.ndarray:
    """(n,) index into GRIPPER_STATES of each waypoint's status."""
    return np.argmax(traj[:, GRIPPER], axis=1)


def _status_counts(status: np.ndarray) -> np.ndarray:
    """(3,) waypoints open, closed, holding."""
    return np.bincount(status, minlength=len(GRIPPER_STATES))


def _shares_named(traj, name: str) -> np.ndarray:
    """(3,) open / close / hold fractions of one trajectory; errors name it ``name``."""
    traj = validate_trajectory(traj, name)
    return _status_counts(_gripper_status(traj)) / len(traj)


def _transitions(status: np.ndarray) -> int:
    return int(np.count_nonzero(status[1:] != status[:-1]))


def _path_length(traj: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(traj[:, POSITION], axis=0), axis=1).sum())


def _rotation_sum(traj: np.ndarray) -> float:
    quat = traj[:, QUATERNION]
    return float(rotation_angle(quat[:-1], quat[1:]).sum())
