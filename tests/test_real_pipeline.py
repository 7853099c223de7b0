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
