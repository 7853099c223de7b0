"""The golden test's fabricated twin: a small export of the real one's format whose committed
results (``tests/golden/twin/``, laid out like ``reports/real``) the model-free recomputation
must reproduce, so that a clone without ../shared guards the same code as the real golden test.

Pairs and demonstrations are planted at the edges of the rules that decide the folds: two
consecutive pairs whose grids correlate just above ``evaluate.groups.adjacent_corr`` and two
just below it, two far-apart pairs just above and just below ``duplicate_corr``, and two
demonstrations of other pairs just inside and just outside ``copy_tolerance_m`` (:data:`PLANTED`).
Moving any of those settings past its planted value changes the groups, the folds or a fold's
training demonstrations, hence the twin's scores.

    python -m tests.helpers.golden_twin --update    # rewrite tests/golden/twin (a change meant to move it)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from tests.helpers.dme_export import fabricate_export, save_export
from trajsynth.paths import ROOT

TWIN_DIR = ROOT / "tests" / "golden" / "twin"
N_PAIRS = 40
# (pair, pair, planted value): grids' centred correlation, or a copy's Chebyshev distance in metres
PLANTED = {
    "adjacent_corr": [(4, 5, 0.905), (11, 12, 0.895)],
    "duplicate_corr": [(2, 21, 0.9993), (7, 30, 0.9986)],
    "copy_tolerance_m": [(15, 25, 0.0008), (16, 26, 0.0012)],
}


def centred_corr(pc: np.ndarray) -> np.ndarray:
    """(P, P) correlation of the grids as the grouping rule computes it (centred over the pairs)."""
    z = pc - pc.mean(axis=0)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    return z @ z.T


def plant_corr(pc: np.ndarray, i: int, j: int, target: float, own: np.ndarray) -> None:
    """Make pair ``j``'s grid pair ``i``'s plus ``t`` times ``own`` (its fabricated grid), with
    ``t`` bisected until the centred correlation of the two is ``target`` (to 1e-7)."""
    lo, hi = 0.0, 10.0
    for _ in range(200):
        t = (lo + hi) / 2
        pc[j] = pc[i] + t * own
        corr = centred_corr(pc)[i, j]
        if abs(corr - target) < 1e-7:
            return
        lo, hi = (t, hi) if corr > target else (lo, t)
    raise RuntimeError(f"could not plant a correlation of {target} between pairs {i} and {j}")


def twin_export(folder: Path) -> Path:
    """Write the twin export into ``folder`` (the same bytes every time) and return it."""
    counts = [3 + (j * 7) % 4 for j in range(N_PAIRS)]  # 3 to 6 demonstrations per pair
    fab = fabricate_export(folder, counts, vocabulary=12, grid=64, seed=28)
    pc, traj = fab.pair_pc.copy(), fab.traj.copy()
    own = {j: pc[j].copy() for _, j, _ in PLANTED["adjacent_corr"] + PLANTED["duplicate_corr"]}
    for _ in range(20):  # each planting moves the centring a little: plant again until all hold
        for i, j, corr in PLANTED["adjacent_corr"] + PLANTED["duplicate_corr"]:
            plant_corr(pc, i, j, corr, own[j])
        planted = centred_corr(pc)
        if all(abs(planted[i, j] - c) < 1e-6 for i, j, c in PLANTED["adjacent_corr"] + PLANTED["duplicate_corr"]):
            break
    else:
        raise RuntimeError("the planted correlations do not settle")
    first = np.concatenate([[0], np.cumsum(counts)])  # each pair's first demonstration
    for i, j, distance in PLANTED["copy_tolerance_m"]:
        traj[first[i]] = traj[first[j]]
        traj[first[i], :, 3] += distance  # every waypoint moved along x: a Chebyshev distance of exactly this
    return save_export(folder, traj, fab.demo_lang, fab.pair_lang, pc)


def write_twin(folder: Path, dest: Path = TWIN_DIR) -> None:
    """Recompute the twin from the export in ``folder`` and write its results under ``dest``."""
    from trajsynth.config import load_config
    from trajsynth.workflows.golden import recompute

    r = recompute(load_config("headline", ["experiment=real_data"]), folder)
    (dest / "metrics").mkdir(parents=True, exist_ok=True)
    (dest / "metrics" / "data_card.json").write_text(json.dumps({"fingerprint": r.fingerprint}, indent=2) + "\n")
    r.folds.to_csv(dest / "folds.csv", index=False)
    r.scores.to_parquet(dest / "pair_scores.parquet", index=False, compression="zstd")
    r.table.to_csv(dest / "headline.csv", index=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Rewrite the golden test's twin results.")
    parser.add_argument("--update", action="store_true", help=f"rewrite {TWIN_DIR.relative_to(ROOT)}")
    args = parser.parse_args(argv)
    if not args.update:
        parser.error("nothing to do without --update")
    with tempfile.TemporaryDirectory() as tmp:
        write_twin(twin_export(Path(tmp) / "export"))
    print(f"wrote {TWIN_DIR}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
