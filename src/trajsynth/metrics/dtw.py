"""DTW-MT: Dynamic Time Warping for Manipulation Trajectories (Sung et al.; thesis Section 5-3).

Two trajectories of possibly different lengths are aligned waypoint by waypoint, in order.
For waypoints a = (g_a, p_a, q_a) and b = (g_b, p_b, q_b):

    d_t = |p_a - p_b|                                  (metres)
    d_r = 2 * arccos(|q_a . q_b|)                     (angle of q_b * q_a^-1, radians, in [0, pi])
    d_g = 0 if g_a == g_b else 1
    d   = (d_t / ALPHA_T + d_r / ALPHA_R) * (1 + BETA * d_g)
    w(x) = exp(-GAMMA * |p_x|)                         (waypoints far from the part count less)
    C[i, j] = w(a_i) * w(b_j) * d(a_i, b_j)            (weighting="both": the published metric)

The published weights let a candidate opt out: a trajectory far from the part has w(a) near 0,
so every cost it pays is near 0 (a constant pose 1 m out scores about 3 on the real export,
better than a person's other demonstration). Two other weightings keep the definition and move
the weights, so a candidate ``a`` scored against a reference ``b`` (the expert) cannot:

- ``weighting="expert"``: C[i, j] = w(b_j)^2 * d(a_i, b_j): the reference's weight only,
  squared so that a candidate equal to the reference scores exactly what it does under
  ``both`` (zero) and costs near the part count as much as in the published metric;
- ``weighting="none"``: C[i, j] = d(a_i, b_j), every waypoint alike.

``D`` accumulates ``C`` with the usual steps (i-1, j-1), (i-1, j), (i, j-1); the path is
backtracked from the last pair to (0, 0) choosing the smallest predecessor (ties: diagonal,
then (i-1, j), then (i, j-1)), and DTW-MT = D[n-1, m-1] / (number of cells on that path).

Three implementations of the one definition live here:

- ``dtw_mt_reference``: a plain Python double loop that reads like the definition above. Tests
  and the benchmark compare the compiled code with it; never use it for real work.
- ``dtw_mt``: one pair, through the compiled (numba) kernel.
- ``dtw_mt_matrix``: all pairs of one or two sets of trajectories, in parallel on every core.

The compiled kernel does not store ``D``: it fills it row by row and carries, next to each cell,
the length of the path that the backtrack would take from that cell (1 + the length at the
predecessor the tie rule picks). Backtracking from the last cell follows exactly those choices,
so both give the same path length; the agreement tests check it against the reference. Its
arccos is an inlined copy of the C library's method (``_acos_unit``, within 1 ulp), since one
arccos per cell is most of its time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ..data.records import GRIPPER, GRIPPER_STATES, N_FEATURES, POSITION, QUATERNION
from ..progress import progress_bar

# Parameters of the original DTW-MT (Sung et al., Robobarista).
ALPHA_T = 0.0075  # metres
ALPHA_R = 3.75  # degrees (converted to radians in the formula)
BETA = 1.0  # a gripper mismatch multiplies the cost by (1 + BETA)
GAMMA = 4.0  # per metre, in the weight exp(-GAMMA * |p|)

VARIANTS = ("clean", "public")
# Where the distance weights come from (module docstring): both trajectories (published), the
# reference (second argument) only, or nowhere.
WEIGHTINGS = ("both", "expert", "none")

# |q_a . q_b| of one orientation normalised twice can fall up to ~7 ulps (8e-16) below 1. Dots this
# close to 1 are read as "same orientation" (angle exactly 0): the angles thrown away are below
# 2 * sqrt(2e-14) = 2.8e-7 rad, about ten times the resolution of arccos near 1 in doubles.
SAME_ORIENTATION_TOLERANCE = 1e-14
# A quaternion shorter than this has no usable direction.
MIN_QUATERNION_NORM = 1e-12
# A gripper entry within this of 0 or 1 counts as that value.
ONE_HOT_TOLERANCE = 1e-6

COLUMN_NAMES = (*GRIPPER_STATES, "tx", "ty", "tz", "qx", "qy", "qz", "qw")

# Pairs per compiled call in dtw_mt_matrix: a progress-bar step of roughly this many DTW cells.
_CELLS_PER_CHUNK = 20_000_000


# ----------------------------------------------------------------------------- validation


def _format_values(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _as_trajectory_array(traj, name: str) -> np.ndarray:
    """float64 (n, 10) view of one trajectory, checking only its shape."""
    try:
        arr = np.asarray(traj, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be read as a float array ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != N_FEATURES:
        raise ValueError(
            f"{name}: expected an array of shape (n, 10) "
            f"[open, close, hold, tx, ty, tz, qx, qy, qz, qw], got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: is empty (0 waypoints); a trajectory needs at least one waypoint")
    return arr


def _first_bad_waypoint(flat: np.ndarray) -> tuple[int, str] | None:
    """Check every waypoint of a packed (N, 10) array at once; (row, problem) of the first bad one."""
    finite = np.isfinite(flat)
    if not finite.all():
        row, col = np.argwhere(~finite)[0]
        return int(row), f"has a non-finite value {flat[row, col]} in column {col} ({COLUMN_NAMES[col]})"
    grip = flat[:, GRIPPER]
    near_one = np.abs(grip - 1.0) <= ONE_HOT_TOLERANCE
    near_zero = np.abs(grip) <= ONE_HOT_TOLERANCE
    one_hot = (near_one | near_zero).all(axis=1) & (near_one.sum(axis=1) == 1)
    if not one_hot.all():
        row = int(np.flatnonzero(~one_hot)[0])
        return row, f"gripper is not one-hot: {_format_values(grip[row])}"
    norm = _quaternion_norm(flat[:, QUATERNION])
    if not (norm >= MIN_QUATERNION_NORM).all():
        row = int(np.flatnonzero(~(norm >= MIN_QUATERNION_NORM))[0])
        return row, f"quaternion has (near) zero norm {norm[row]:g}: {_format_values(flat[row, QUATERNION])}"
    return None


def validate_trajectory(traj, name: str = "trajectory") -> np.ndarray:
    """Check one trajectory and return it as float64 (n, 10); raise ValueError naming ``name``.

    Requires: shape (n, 10) with n >= 1; every value finite; each gripper row one-hot (one entry
    within 1e-6 of 1, the other two within 1e-6 of 0); every quaternion of norm >= 1e-12
    (quaternions need not be unit: they are normalised where used).
    """
    arr = _as_trajectory_array(traj, name)
    bad = _first_bad_waypoint(arr)
    if bad is not None:
        raise ValueError(f"{name}: waypoint {bad[0]} {bad[1]}")
    return arr


# ----------------------------------------------------------------------------- geometry


def _quaternion_norm(q: np.ndarray) -> np.ndarray:
    # Written out (not np.linalg.norm) so it rounds exactly like the compiled kernel's arithmetic.
    return np.sqrt(q[..., 0] * q[..., 0] + q[..., 1] * q[..., 1] + q[..., 2] * q[..., 2] + q[..., 3] * q[..., 3])


def unit_quaternions(q) -> np.ndarray:
    """Quaternions (..., 4) scaled to unit norm (x y z w order is kept)."""
    q = np.asarray(q, dtype=np.float64)
    return q / _quaternion_norm(q)[..., None]


def rotation_angle(q_a, q_b) -> np.ndarray:
    """Angle in radians, in [0, pi], of the rotation q_b * q_a^-1; batched over leading axes.

    Computed as 2 * arccos(|q_a . q_b|) on the normalised quaternions, so q and -q (one
    orientation) give 0 and a dot within SAME_ORIENTATION_TOLERANCE of 1 gives exactly 0,
    never NaN.
    """
    ua, ub = unit_quaternions(q_a), unit_quaternions(q_b)
    dot = np.abs(ua[..., 0] * ub[..., 0] + ua[..., 1] * ub[..., 1] + ua[..., 2] * ub[..., 2] + ua[..., 3] * ub[..., 3])
    same = dot >= 1.0 - SAME_ORIENTATION_TOLERANCE
    return np.where(same, 0.0, 2.0 * np.arccos(np.where(same, 1.0, dot)))


def _check_params(
    alpha_t: float, alpha_r: float, beta: float, gamma: float, variant: str
) -> tuple[float, float, float, float, bool]:
    """Validated parameters as the kernels take them: alpha_r in radians, variant as a flag."""
    for key, value in (("alpha_t", alpha_t), ("alpha_r", alpha_r), ("beta", beta), ("gamma", gamma)):
        if not math.isfinite(value):
            raise ValueError(f"DTW-MT parameter {key} must be finite, got {value}")
    if alpha_t <= 0 or alpha_r <= 0:
        raise ValueError(f"DTW-MT parameters alpha_t and alpha_r must be > 0, got {alpha_t}, {alpha_r}")
    if beta < 0 or gamma < 0:
        raise ValueError(f"DTW-MT parameters beta and gamma must be >= 0, got {beta}, {gamma}")
    if variant not in VARIANTS:
        raise ValueError(f"DTW-MT variant must be one of {VARIANTS}, got {variant!r}")
    return float(alpha_t), math.radians(alpha_r), float(beta), float(gamma), variant == "public"


def _check_weighting(weighting: str) -> None:
    if weighting not in WEIGHTINGS:
        raise ValueError(f"DTW-MT weighting must be one of {WEIGHTINGS}, got {weighting!r}")


def _kernel_params(alpha_t: float, alpha_r_rad: float, beta: float) -> tuple[float, float, float]:
    """What the kernel multiplies by: 1 / alpha_t, 2 / alpha_r (it works with d_r / 2), 1 + beta."""
    return 1.0 / alpha_t, 2.0 / alpha_r_rad, 1.0 + beta


# ----------------------------------------------------------------------------- reference


# Out of the mutation run: the reference is the tests' oracle for the compiled kernel (mutating it
# tests the tests against themselves), and its mutants loop for minutes in the property tests.
def dtw_mt_reference(
    a,
    b,
    *,
    alpha_t: float = ALPHA_T,
    alpha_r: float = ALPHA_R,
    beta: float = BETA,
    gamma: float = GAMMA,
    variant: str = "clean",
    weighting: str = "both",
) -> float:  # pragma: no mutate block
    """DTW-MT of two trajectories as a plain double loop over waypoints (slow; for checking).

    Same definition, arguments and result as ``dtw_mt``; see the module docstring.
    """
    a = validate_trajectory(a, "trajectory a")
    b = validate_trajectory(b, "trajectory b")
    alpha_t, alpha_r_rad, beta, gamma, public = _check_params(alpha_t, alpha_r, beta, gamma, variant)
    _check_weighting(weighting)
    n, m = len(a), len(b)

    cost = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            p_a, p_b = a[i, POSITION], b[j, POSITION]
            d_t = float(np.linalg.norm(p_a - p_b))
            d_r = float(rotation_angle(a[i, QUATERNION], b[j, QUATERNION]))
            d_g = 0.0 if np.argmax(a[i, GRIPPER]) == np.argmax(b[j, GRIPPER]) else 1.0
            d = (d_t / alpha_t + d_r / alpha_r_rad) * (1.0 + beta * d_g)
            w_a = math.exp(-gamma * float(np.linalg.norm(p_a)))
            w_b = math.exp(-gamma * float(np.linalg.norm(p_b)))
            if weighting == "expert":
                w_a = w_b
            elif weighting == "none":
                w_a = w_b = 1.0
            cost[i, j] = w_a * w_b * d

    acc = np.empty((n, m))
    acc[0, 0] = cost[0, 0]
    for j in range(1, m):
        # public tool: the sum of the earlier *accumulated* first-row values, plus this cost
        acc[0, j] = (sum(acc[0, :j]) if public else acc[0, j - 1]) + cost[0, j]
    for i in range(1, n):
        acc[i, 0] = (sum(acc[:i, 0]) if public else acc[i - 1, 0]) + cost[i, 0]
    for i in range(1, n):
        for j in range(1, m):
            acc[i, j] = cost[i, j] + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])

    i, j, path_cells = n - 1, m - 1, 1
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            diag, up, left = acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1]
            if diag <= up and diag <= left:
                i, j = i - 1, j - 1
            elif up <= left:
                i -= 1
            else:
                j -= 1
        path_cells += 1
    return float(acc[n - 1, m - 1] / path_cells)


# ----------------------------------------------------------------------------- compiled kernel

# Coefficients of the rational approximation R(z) of asin(x) = x + x * R(x^2) on |x| <= 0.5,
# from fdlibm's e_acos.c (the one most C libraries use for acos).
_PS = (1.66666666666666657415e-01, -3.25565818622400915405e-01, 2.01212532134862925881e-01,
       -4.00555345006794114027e-02, 7.91534994289814532176e-04, 3.47933107596021167570e-05)  # fmt: skip
_QS = (-2.40339491173441421878e00, 2.02094576023350569471e00, -6.88283971605453293030e-01, 7.70381505559019352791e-02)


@njit(cache=True, inline="always")
def _asin_ratio(z):
    p = z * (_PS[0] + z * (_PS[1] + z * (_PS[2] + z * (_PS[3] + z * (_PS[4] + z * _PS[5])))))
    q = 1.0 + z * (_QS[0] + z * (_QS[1] + z * (_QS[2] + z * _QS[3])))
    return p / q


@njit(cache=True, inline="always")
def _acos_unit(x):
    """arccos(x) for x in [0, 1], within 1 ulp of math.acos, about twice as fast (inlined).

    The kernel spends most of its time in arccos (one per cell); this is fdlibm's method:
    x <= 0.5: pi/2 - asin(x); x > 0.5: 2 * asin(sqrt((1 - x) / 2)), where 1 - x is exact.
    """
    if x <= 0.5:
        return 0.5 * math.pi - (x + x * _asin_ratio(x * x))
    z = (1.0 - x) * 0.5
    s = math.sqrt(z)
    return 2.0 * (s + s * _asin_ratio(z))


@njit(cache=True, nogil=True)
def _pair_kernel(
    grip_a, pos_a, quat_a, weight_a, start_a, n_a,
    grip_b, pos_b, quat_b, weight_b, start_b, n_b,
    per_metre, per_half_radian, mismatch_factor, public,
    acc_prev, acc_cur, len_prev, len_cur,
):  # fmt: skip
    """DTW-MT of waypoints [start_a, start_a + n_a) of A against [start_b, start_b + n_b) of B.

    Parameters as ``_kernel_params`` makes them. ``acc_*`` (float) and ``len_*`` (int) are
    scratch rows of at least n_b entries: the accumulated cost and backtracked path length of
    the previous and the current row.
    """
    same_dot = 1.0 - SAME_ORIENTATION_TOLERANCE
    first_col_sum = 0.0  # public variant: sum of the accumulated first-column values so far
    for i in range(n_a):
        ia = start_a + i
        ax, ay, az = pos_a[ia, 0], pos_a[ia, 1], pos_a[ia, 2]
        qx, qy, qz, qw = quat_a[ia, 0], quat_a[ia, 1], quat_a[ia, 2], quat_a[ia, 3]
        ga, wa = grip_a[ia], weight_a[ia]
        first_row_sum = 0.0  # public variant, row 0 only
        for j in range(n_b):
            ib = start_b + j
            dx, dy, dz = ax - pos_b[ib, 0], ay - pos_b[ib, 1], az - pos_b[ib, 2]
            d_t = math.sqrt(dx * dx + dy * dy + dz * dz)
            dot = abs(qx * quat_b[ib, 0] + qy * quat_b[ib, 1] + qz * quat_b[ib, 2] + qw * quat_b[ib, 3])
            half_d_r = 0.0 if dot >= same_dot else _acos_unit(dot)  # d_r / 2
            d = d_t * per_metre + half_d_r * per_half_radian
            if ga != grip_b[ib]:
                d = d * mismatch_factor
            c = wa * weight_b[ib] * d

            if i == 0 and j == 0:
                acc, length = c, 1
            elif i == 0:
                acc = (first_row_sum if public else acc_cur[j - 1]) + c
                length = j + 1
            elif j == 0:
                acc = (first_col_sum if public else acc_prev[0]) + c
                length = i + 1
            else:
                diag, up, left = acc_prev[j - 1], acc_prev[j], acc_cur[j - 1]
                if diag <= up and diag <= left:
                    acc, length = c + diag, len_prev[j - 1] + 1
                elif up <= left:
                    acc, length = c + up, len_prev[j] + 1
                else:
                    acc, length = c + left, len_cur[j - 1] + 1
            acc_cur[j] = acc
            len_cur[j] = length
            if i == 0:
                first_row_sum += acc
            if j == 0:
                first_col_sum += acc
        acc_prev, acc_cur = acc_cur, acc_prev
        len_prev, len_cur = len_cur, len_prev
    return acc_prev[n_b - 1] / len_prev[n_b - 1]


@njit(cache=True, nogil=True)
def _one_pair(
    grip_a,
    pos_a,
    quat_a,
    weight_a,
    grip_b,
    pos_b,
    quat_b,
    weight_b,
    per_metre,
    per_half_radian,
    mismatch_factor,
    public,
):
    n_b = grip_b.shape[0]
    acc_prev, acc_cur = np.empty(n_b), np.empty(n_b)
    len_prev, len_cur = np.empty(n_b, dtype=np.int64), np.empty(n_b, dtype=np.int64)
    return _pair_kernel(
        grip_a, pos_a, quat_a, weight_a, 0, grip_a.shape[0],
        grip_b, pos_b, quat_b, weight_b, 0, n_b,
        per_metre, per_half_radian, mismatch_factor, public, acc_prev, acc_cur, len_prev, len_cur,
    )  # fmt: skip


@njit(cache=True, parallel=True)
def _many_pairs(
    pair_a, pair_b, out, mirror,
    grip_a, pos_a, quat_a, weight_a, starts_a,
    grip_b, pos_b, quat_b, weight_b, starts_b, max_len_b,
    per_metre, per_half_radian, mismatch_factor, public, n_blocks,
):  # fmt: skip
    """out[pair_a[k], pair_b[k]] = DTW-MT for every k (and the mirrored cell when ``mirror``).

    Pairs are dealt to ``n_blocks`` blocks round-robin (block b takes k = b, b + n_blocks, ...),
    so that every thread gets a like mix of long and short trajectories; each block has its
    own scratch rows.
    """
    n_pairs = pair_a.shape[0]
    for block in prange(n_blocks):
        acc_prev, acc_cur = np.empty(max_len_b), np.empty(max_len_b)
        len_prev, len_cur = np.empty(max_len_b, dtype=np.int64), np.empty(max_len_b, dtype=np.int64)
        for k in range(block, n_pairs, n_blocks):
            ta, tb = pair_a[k], pair_b[k]
            value = _pair_kernel(
                grip_a, pos_a, quat_a, weight_a, starts_a[ta], starts_a[ta + 1] - starts_a[ta],
                grip_b, pos_b, quat_b, weight_b, starts_b[tb], starts_b[tb + 1] - starts_b[tb],
                per_metre, per_half_radian, mismatch_factor, public, acc_prev, acc_cur, len_prev, len_cur,
            )  # fmt: skip
            out[ta, tb] = value
            if mirror:
                out[tb, ta] = value


# ----------------------------------------------------------------------------- packing


@dataclass
class _Packed:
    """Validated trajectories packed end to end, with the per-waypoint terms the kernel needs."""

    grip: np.ndarray  # (N,) int64 gripper index (0 open, 1 close, 2 hold)
    pos: np.ndarray  # (N, 3) positions
    quat: np.ndarray  # (N, 4) unit quaternions
    weight: np.ndarray  # (N,) exp(-gamma * |p|)
    starts: np.ndarray  # (K + 1,) int64: trajectory k is rows starts[k]:starts[k + 1]

    @property
    def count(self) -> int:
        return len(self.starts) - 1

    @property
    def max_length(self) -> int:
        return int(np.diff(self.starts).max()) if self.count else 0


def _pack(flat: np.ndarray, starts: np.ndarray, gamma: float, weight_power: int = 1) -> _Packed:
    """``weight_power``: each waypoint's weight is exp(-gamma |p|) to this power (0: all ones;
    2: the reference side of ``weighting="expert"``, whose candidate side has power 0)."""
    pos = np.ascontiguousarray(flat[:, POSITION])
    norm_p = np.sqrt(pos[:, 0] * pos[:, 0] + pos[:, 1] * pos[:, 1] + pos[:, 2] * pos[:, 2])
    weight = np.exp(-gamma * norm_p)
    return _Packed(
        grip=np.ascontiguousarray(np.argmax(flat[:, GRIPPER], axis=1).astype(np.int64)),
        pos=pos,
        quat=np.ascontiguousarray(unit_quaternions(flat[:, QUATERNION])),
        weight=weight if weight_power == 1 else weight * weight if weight_power == 2 else np.ones_like(weight),
        starts=starts.astype(np.int64),
    )


def _weight_powers(weighting: str) -> tuple[int, int]:
    """(candidate side, reference side) powers of the weight for ``_pack``."""
    _check_weighting(weighting)
    return {"both": (1, 1), "expert": (0, 2), "none": (0, 0)}[weighting]


def _pack_set(trajs, label: str, gamma: float, weight_power: int = 1) -> _Packed:
    """Validate a list of (n_k, 10) trajectories or an (K, n, 10) array and pack it.

    Errors name the trajectory as ``trajectory k (label[k])``.
    """
    if isinstance(trajs, np.ndarray) and trajs.ndim == 3:
        arr = np.asarray(trajs, dtype=np.float64)
        if arr.shape[2] != N_FEATURES or arr.shape[1] == 0:
            raise ValueError(f"{label}: expected an array of shape (K, n, 10) with n >= 1, got shape {arr.shape}")
        flat = arr.reshape(-1, N_FEATURES)
        starts = np.arange(arr.shape[0] + 1) * arr.shape[1]
    else:
        if isinstance(trajs, np.ndarray) and trajs.ndim != 3 and trajs.dtype != object:
            raise ValueError(
                f"{label}: expected a sequence of (n, 10) trajectories or an array of shape (K, n, 10), "
                f"got an array of shape {trajs.shape} (wrap a single trajectory in a list)"
            )
        if not isinstance(trajs, (Sequence, np.ndarray)):
            trajs = list(trajs)
        items = [_as_trajectory_array(t, f"trajectory {k} ({label}[{k}])") for k, t in enumerate(trajs)]
        lengths = np.array([len(t) for t in items], dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(lengths)])
        flat = np.concatenate(items) if items else np.empty((0, N_FEATURES))
    bad = _first_bad_waypoint(flat)
    if bad is not None:
        row, problem = bad
        k = int(np.searchsorted(starts, row, side="right") - 1)
        raise ValueError(f"trajectory {k} ({label}[{k}]): waypoint {row - starts[k]} {problem}")
    return _pack(flat, starts, gamma, weight_power)


# ----------------------------------------------------------------------------- public API


def dtw_mt(
    a,
    b,
    *,
    alpha_t: float = ALPHA_T,
    alpha_r: float = ALPHA_R,
    beta: float = BETA,
    gamma: float = GAMMA,
    variant: str = "clean",
    weighting: str = "both",
) -> float:
    """DTW-MT between two trajectories (n, 10) and (m, 10) (Sung et al.; thesis Section 5-3).

    The definition is the module docstring's. Parameters default to the original's: ``alpha_t``
    in metres, ``alpha_r`` in degrees, ``beta`` the extra factor of a gripper mismatch, ``gamma``
    per metre in the distance weight. Quaternions are normalised first; q and -q are one
    orientation.

    ``variant="clean"`` (default) is the definition: the first row and column of D are running
    sums of costs, D[0, j] = D[0, j-1] + C[0, j]. ``variant="public"`` reproduces the public
    Robobarista tool, which fills them with the sum of the earlier *accumulated* values,
    D[0, j] = D[0, 0] + D[0, 1] + ... + D[0, j-1] + C[0, j], and likewise
    D[i, 0] = D[0, 0] + ... + D[i-1, 0] + C[i, 0]. Everything else (the interior recursion, the
    backtrack and its tie order, the normalisation) is the same. This inflates the edge cells,
    can change the path and gives higher scores; use it only to compare with published figures.
    (The tool's two other flaws, the unclipped arccos and the unnormalised quaternions, are not
    reproduced: this function never returns NaN.)

    ``weighting`` (module docstring): ``both`` (default) is the published metric, ``expert``
    weights each cost by ``b``'s waypoint only (pass the expert as ``b``), ``none`` not at all.

    Not always symmetric: swapping a and b swaps the tie order of the (i-1, j) and (i, j-1)
    steps, which can pick a path of another length when those two tie.
    """
    a = validate_trajectory(a, "trajectory a")
    b = validate_trajectory(b, "trajectory b")
    alpha_t, alpha_r_rad, beta, gamma, public = _check_params(alpha_t, alpha_r, beta, gamma, variant)
    power_a, power_b = _weight_powers(weighting)
    pa = _pack(a, np.array([0, len(a)]), gamma, power_a)
    pb = _pack(b, np.array([0, len(b)]), gamma, power_b)
    coefficients = _kernel_params(alpha_t, alpha_r_rad, beta)
    value = _one_pair(pa.grip, pa.pos, pa.quat, pa.weight, pb.grip, pb.pos, pb.quat, pb.weight, *coefficients, public)
    return float(value)


def dtw_mt_matrix(
    trajs_a,
    trajs_b=None,
    *,
    alpha_t: float = ALPHA_T,
    alpha_r: float = ALPHA_R,
    beta: float = BETA,
    gamma: float = GAMMA,
    variant: str = "clean",
    weighting: str = "both",
    progress: bool | None = None,
) -> np.ndarray:
    """All-pairs DTW-MT: float64 (len(trajs_a), len(trajs_b)); M[i, j] = dtw_mt(trajs_a[i], trajs_b[j]).

    ``trajs_a`` / ``trajs_b``: a sequence of (n_k, 10) arrays (lengths may differ) or one array
    (K, n, 10). With ``trajs_b=None`` the matrix of ``trajs_a`` against itself is returned:
    each unordered pair is computed once, as dtw_mt(trajs_a[i], trajs_a[j]) with i < j, and
    written to both triangles; the diagonal is 0 (with a ``weighting`` other than ``both`` the
    matrix is not symmetric, so every ordered pair is computed). Parameters, ``variant`` and
    ``weighting`` are ``dtw_mt``'s (``trajs_b`` is the reference side).

    Runs the compiled kernel on all of numba's threads (every core by default), in chunks of
    rows; ``progress=None`` shows a tqdm bar only on a terminal and only once the work has
    taken more than two seconds, ``True`` always, ``False`` never.
    """
    alpha_t, alpha_r_rad, beta, gamma, public = _check_params(alpha_t, alpha_r, beta, gamma, variant)
    power_a, power_b = _weight_powers(weighting)
    A = _pack_set(trajs_a, "trajs_a", gamma, power_a)
    symmetric = trajs_b is None and weighting == "both"
    if symmetric:
        B = A
    elif trajs_b is None:  # one set against itself, weighted asymmetrically: every ordered pair
        B = _pack_set(trajs_a, "trajs_a", gamma, power_b)
    else:
        B = _pack_set(trajs_b, "trajs_b", gamma, power_b)
    out = np.zeros((A.count, B.count))
    if A.count == 0 or B.count == 0:
        return out

    # Pairs per row, then rows grouped into chunks of about _CELLS_PER_CHUNK cells.
    rows = np.arange(A.count)
    pairs_per_row = (A.count - 1 - rows) if symmetric else np.full(A.count, B.count)
    total_pairs = int(pairs_per_row.sum())
    cells_per_pair = max(1, A.max_length * B.max_length)
    pairs_per_chunk = max(1, _CELLS_PER_CHUNK // cells_per_pair)
    chunk_ends = np.searchsorted(np.cumsum(pairs_per_row), np.arange(pairs_per_chunk, total_pairs, pairs_per_chunk))
    bounds = np.unique(np.concatenate([[0], chunk_ends + 1, [A.count]]))
    n_blocks = 4 * numba.get_num_threads()
    per_metre, per_half_radian, mismatch_factor = _kernel_params(alpha_t, alpha_r_rad, beta)

    delay = 2.0 if progress is None else 0.0
    with progress_bar(
        total=total_pairs, unit="pair", unit_scale=True, desc="DTW-MT", show=progress, delay=delay
    ) as bar:
        for r0, r1 in zip(bounds[:-1], bounds[1:]):
            counts = pairs_per_row[r0:r1]
            n_chunk = int(counts.sum())
            if n_chunk == 0:
                continue
            pair_a = np.repeat(rows[r0:r1], counts)
            first_col = (rows[r0:r1] + 1) if symmetric else np.zeros(r1 - r0, dtype=np.int64)
            # column index: the row's first column plus the pair's position within its row
            row_offset = np.repeat(np.cumsum(counts) - counts, counts)
            pair_b = np.repeat(first_col, counts) + (np.arange(n_chunk) - row_offset)
            _many_pairs(
                pair_a, pair_b, out, symmetric,
                A.grip, A.pos, A.quat, A.weight, A.starts,
                B.grip, B.pos, B.quat, B.weight, B.starts, B.max_length,
                per_metre, per_half_radian, mismatch_factor, public, min(n_blocks, n_chunk),
            )  # fmt: skip
            bar.update(n_chunk)
    return out
