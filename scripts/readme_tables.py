"""The tables of docs/results.md: the real export's cross-validated evaluation, printed from the committed
reports/real/headline.csv and validation.csv (so no number in them is typed by hand).

    python scripts/readme_tables.py            # the headline's selected rows, then the generators

Selected rows: the ceilings, retrieval, the control, the flow and the best RNN-MDN decodings, the
floors and the gaming floors, sorted by the headline metric. Generators: every generator row with
its validation score, its test score, and its paired differences against the best competitor.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from trajsynth.evaluation.fold_scoring import GENERATOR_PREFIXES  # noqa: E402
from trajsynth.evaluation.methods import CHOSEN  # noqa: E402

REAL = ROOT / "reports" / "real"
SELECTED = (
    "oracle_retrieval",
    "same_pair_medoid",
    "same_pair",
    "flow_rmbr",
    "flow_mbr",
    CHOSEN,
    "raw_pool_mbr",
    "random_replay_rmbr",
    "rnn_mdn_guided_rstart_rmbr",
    "rnn_mdn_none_rstart_rmbr",
    "rnn_mdn_full_rstart_rmbr",
    "raw_feature_nn",
    "raw_pool_mbr_x2",
    "knn_medoid",
    "dme_nn",
    "raw_pool_mbr_x3",
    "rnn_mdn_full",
    "stand_still",
    "chance",
    "stand_still_far",
    "hover_far",
)


def cell(t: pd.DataFrame, method: str, metric: str, digits: int = 2) -> str:
    r = t.loc[(method, metric)]
    return f"{r['mean']:.{digits}f} [{r.ci_low:.{digits}f}, {r.ci_high:.{digits}f}]"


def main() -> None:
    h = pd.read_csv(REAL / "headline.csv")
    v = pd.read_csv(REAL / "validation.csv")
    fair = h[h.protocol == "fair"].set_index(["method", "metric"])
    val = v[v.protocol == "fair"].set_index(["method", "metric"])
    rows = [m for m in SELECTED if (m, "dtw_mt_expert") in fair.index]
    rows.sort(key=lambda m: fair.loc[(m, "dtw_mt_expert"), "mean"])
    print(
        "| method | `dtw_mt_expert` (headline) | success | published `dtw_mt` | interaction translation (cm)"
        " | interaction rotation (deg) |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for m in rows:
        print(
            f"| `{m}` | {cell(fair, m, 'dtw_mt_expert')} | {cell(fair, m, 'success', 3)} | {cell(fair, m, 'dtw_mt')}"
            f" | {cell(fair, m, 'interaction_translation_cm', 1)} | {cell(fair, m, 'interaction_rotation_deg', 1)} |"
        )
    print()
    gens = [
        m
        for m in fair.index.get_level_values(0).unique()
        if (m.startswith(GENERATOR_PREFIXES) or m == CHOSEN) and (m, "dtw_mt_expert_paired_diff") in fair.index
    ]
    gens.sort(key=lambda m: fair.loc[(m, "dtw_mt_expert"), "mean"])
    print(
        "| generator | validation `dtw_mt_expert` | test `dtw_mt_expert` | minus competitor, paired | minus control,"
        " paired | test success | test `dtw_mt` | minus competitor, paired | interaction cm |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for m in gens:
        print(
            f"| `{m}` | {cell(val, m, 'dtw_mt_expert')} | {cell(fair, m, 'dtw_mt_expert')}"
            f" | {cell(fair, m, 'dtw_mt_expert_paired_diff')} | {cell(fair, m, 'dtw_mt_expert_vs_control_paired_diff')}"
            f" | {cell(fair, m, 'success', 3)} | {cell(fair, m, 'dtw_mt')} | {cell(fair, m, 'dtw_mt_paired_diff')}"
            f" | {cell(fair, m, 'interaction_translation_cm', 1)} |"
        )


if __name__ == "__main__":
    main()
