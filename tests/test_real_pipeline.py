"""The committed results of the real-data pipeline (pipelines/real/dvc.yaml): the report
exists, names a clean commit of this history, and leads with the cross-validated headline.
They read only files committed to git (reports/real/, pipelines/real/dvc.lock) and the git
history, never ../shared, so they run in every clone, with or without the real data."""

import re
import subprocess

import pandas as pd

from trajsynth.evaluation.methods import CEILINGS, FLOORS
from trajsynth.paths import ROOT

REAL = ROOT / "reports" / "real"


def test_real_report_names_a_clean_commit_of_this_history():
    md = (REAL / "report.md").read_text()
    m = re.search(r"at git commit ([0-9a-f]{40})(-dirty)?", md)
    assert m, "the report must state the commit it was made from"
    assert m.group(2) is None, "the real-data report was made from a dirty tree"
    ancestor = subprocess.run(["git", "merge-base", "--is-ancestor", m.group(1), "HEAD"], cwd=ROOT)
    assert ancestor.returncode == 0, f"{m.group(1)} is not in this history"
    assert md.index("Headline") < md.index("Table 5-3")  # the headline leads, the reproductions follow
    assert (ROOT / "pipelines" / "real" / "dvc.lock").exists()


def test_real_headline_has_every_floor_and_ceiling_from_five_folds_under_both_protocols():
    t = pd.read_csv(REAL / "headline.csv")
    for protocol in ("fair", "thesis"):
        rows = t[(t.protocol == protocol) & (t.metric == "dtw_mt")]
        assert set(FLOORS) | set(CEILINGS) <= set(rows.method), protocol
        assert (
            (rows.n_folds >= 5).all() and (rows.ci_low <= rows["mean"]).all() and (rows["mean"] <= rows.ci_high).all()
        )
        assert any(m.startswith("rnn_mdn_") for m in rows.method)
    assert (t.metric == "dtw_mt_paired_diff").any()


def test_no_gaming_floor_wins_the_headline_metric():
    """The committed headline's metric cannot be won by answers that do nothing near the part
    (issue 21's conditions), and every generator row is reported beside the control."""
    t = pd.read_csv(REAL / "headline.csv")
    fair = t[t.protocol == "fair"].set_index(["method", "metric"])["mean"]
    head = "dtw_mt_expert"
    best_retrieval = min(
        fair[(m, head)] for m in ("dme_nn", "nn_replay", "knn_medoid", "raw_feature_nn", "raw_pool_mbr")
    )
    assert fair[("hover_far", head)] >= fair[("chance", head)]
    for scaled in ("raw_pool_mbr_x2", "raw_pool_mbr_x3"):
        assert fair[(scaled, head)] >= fair[("raw_pool_mbr", head)]
    for still in ("stand_still", "stand_still_far"):
        assert fair[(still, head)] >= best_retrieval
        assert fair[(still, "success")] <= fair[("chance", "success")]
    assert fair[("hover_far", "success")] <= fair[("chance", "success")]
    # the published metric is the one that was gamed: hovering 1 m away beats chance there
    assert fair[("hover_far", "dtw_mt")] < fair[("chance", "dtw_mt")]
    assert ("random_replay_rmbr", head) in fair.index and ("generator_chosen", f"{head}_paired_diff") in fair.index


def test_target_json_is_the_verdict_of_the_committed_headline():
    """target.json says what headline.csv says, part by part; the flow's rows and every
    generator's paired difference to the control are in the table."""
    import json

    import pytest

    from trajsynth.evaluation.headline import target_verdict

    t = pd.read_csv(REAL / "headline.csv")
    committed = json.loads((REAL / "target.json").read_text())
    again = target_verdict(t)
    for part in ("dtw_mt_expert", "dtw_mt", "interaction_translation_cm", "interaction_rotation_deg"):
        for key, value in again[part].items():
            # headline.csv keeps 6 significant digits; target.json was computed before the rounding
            if isinstance(value, dict):  # vs_control
                value = {k: pytest.approx(v, rel=1e-4, abs=1e-4) if k != "control" else v for k, v in value.items()}
            elif isinstance(value, float | list):
                value = pytest.approx(value, rel=1e-4, abs=1e-4)
            assert committed[part][key] == value, (part, key)
    assert committed["met"] == again["met"]
    fair = t[t.protocol == "fair"]
    assert {"flow_mbr", "flow_rmbr"} <= set(fair.method)
    control = fair[fair.metric == "dtw_mt_expert_vs_control_paired_diff"]
    assert {"flow_mbr", "flow_rmbr", "generator_chosen"} <= set(control.method)


def test_the_real_package_deploys_the_generator_row_best_on_validation():
    """`package` ships the generator row with the lowest pooled validation score of the headline
    metric over the folds (reports/real/validation.csv: validation pairs only, never test), and
    the model card names that row."""
    from trajsynth.config import validate
    from trajsynth.evaluation.fold_scoring import GENERATOR_PREFIXES
    from trajsynth.evaluation.methods import CHOSEN
    from trajsynth.evaluation.scoring import HEADLINE_METRIC
    from trajsynth.workflows.package import headline_row

    from .helpers.project import compose_config

    v = pd.read_csv(REAL / "validation.csv")
    v = v[(v.protocol == "fair") & (v.metric == HEADLINE_METRIC) & v.method.str.startswith(GENERATOR_PREFIXES)]
    best = v[v.method != CHOSEN].set_index("method")["mean"].idxmin()
    row = headline_row(validate(compose_config("package", ["experiment=real_data"])))
    assert row == best
    assert f"**{row}** (this recipe)" in (REAL / "model_card.md").read_text()
