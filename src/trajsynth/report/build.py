"""Collect the pipeline's outputs into report sections (no hand-edited numbers).

Everything shown is read from the files the stages wrote (reports/metrics, reports/tables,
reports/figures, reports/ablations.csv), the run ids and commits too (reports/runs, see
trajsynth.tracking.provenance): never from whichever run is newest in the MLflow store.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..config.schema import EvaluateConfig
from ..evaluation.headline import COMPETITORS, best_of, is_generator, wide
from ..evaluation.methods import CHOSEN, FAR_M
from ..evaluation.scoring import HEADLINE_METRIC
from ..io import read_bytes, read_csv, read_json
from ..metrics import ACCURACY_THRESHOLD_GENERATED
from ..metrics.success import SUCCESS_DTW_MT, SUCCESS_ROTATION_DEG, SUCCESS_TRANSLATION_CM
from ..plots.embedding import plot_curves
from . import thesis_results
from .summary import summary_metrics

STAGES = (
    "download",
    "preprocess",
    "dtw_matrix",
    "train_encoder",
    "export_contexts",
    "tsne",
    "train_decoder",
    "ablations",
    "crossval",
    "headline",
)  # the stages whose runs the provenance table names, in pipeline order


@dataclass
class Section:
    title: str
    text: list[str] = field(default_factory=list)
    tables: list[tuple[str, pd.DataFrame]] = field(default_factory=list)
    figures: list[tuple[str, Path]] = field(default_factory=list)
    code: str | None = None


def _json(path: Path) -> dict | None:
    return read_json(path) if path.exists() else None


def _csv(path: Path, **kw) -> pd.DataFrame | None:
    return read_csv(path, **kw) if path.exists() else None


def beside_thesis(ours: pd.DataFrame, name: str) -> pd.DataFrame:
    """Our table with the thesis's published figure in a column beside each of ours."""
    thesis = thesis_results.TABLES[name]
    ours = ours.copy()
    columns = {}
    for col in thesis.columns:
        if col in ours.columns:
            columns[f"{col} (ours)"] = ours[col]
            columns[f"{col} (thesis)"] = thesis[col].reindex(ours.index)
    for col in ours.columns:  # our intervals and extra metrics after the side-by-side columns
        if col not in thesis.columns:
            columns[col] = ours[col]
    return pd.DataFrame(columns, index=ours.index).round(3)


def demote_headings(markdown: str, levels: int) -> str:
    """A stage's own Markdown inside a section: every heading ``levels`` deeper, so its "# title" and
    "## cluster 0" sit under the section's "##" instead of beside it."""
    return re.sub(r"^(#{1,6}) ", lambda m: "#" * min(6, len(m.group(1)) + levels) + " ", markdown, flags=re.M)


def data_section(reports: Path, title: str = "Data card") -> Section | None:
    card = _json(reports / "metrics" / "data_card.json")
    if card is None:
        return None
    s = Section(title)
    counts = {
        k: card[k]
        for k in (
            "source",
            "n_objects",
            "n_pairs",
            "n_demos",
            "n_users",
            "vocabulary_size",
            "pc_grid_size",
            "n_skipped",
            "pairs_without_demos",
        )
        if k in card
    }
    s.tables.append(("counts", pd.DataFrame([counts])))
    s.tables.append(("split", pd.DataFrame(card["split"]).T))
    if "family" in card:
        s.tables.append(("demonstrations per task family", pd.DataFrame(card["family"]).T))
    if "raw_waypoints_histogram" in card:
        s.tables.append(
            ("raw waypoints per demonstration", pd.DataFrame([card["raw_waypoints_histogram"]], index=["demos"]))
        )
    return s


def encoder_sections(reports: Path) -> list[Section]:
    enc = _json(reports / "metrics" / "encoder.json")
    out = []
    if enc is not None:
        s = Section("Encoder (DME) and the retrieval baselines")
        s.text.append(
            "Share of satisfied constraints (Equation 4-1) and the hinge loss on the training and "
            "test split; the baselines compare a test pair's retrieved demonstration with its expert "
            "(its optimal demonstration) at 25 waypoints."
        )
        keys = [k for k in enc if k.startswith(("train/", "test/"))]
        s.tables.append(("encoder", pd.DataFrame([{k: enc[k] for k in keys}]).round(4)))
        rows = [
            {"model": m, "dtw_mt": enc.get(f"{p}/dtw_mt"), "accuracy": enc.get(f"{p}/accuracy")}
            for m, p in (("chance", "chance"), ("nearest_neighbour", "nn"))
        ]
        s.tables.append(("baselines", pd.DataFrame(rows).set_index("model").round(3)))
        s.figures.append(("training curves", reports / "figures" / "encoder" / "curves.png"))
        out.append(s)
    tsne = reports / "figures" / "tsne"
    if (tsne / "tsne.png").exists():
        s = Section("t-SNE of the pair embeddings (thesis Figure 5-16)")
        s.figures.append(("t-SNE", tsne / "tsne.png"))
        if (tsne / "clusters.md").exists():
            s.text.append(demote_headings(read_bytes(tsne / "clusters.md").decode(), 2))
        out.append(s)
    return out


def decoder_sections(reports: Path) -> list[Section]:
    tables = reports / "tables" / "decoder"
    out = []
    curves = _json(reports / "plots" / "decoder_curves.json")
    dec = _json(reports / "metrics" / "decoder.json")
    if curves:
        history = pd.DataFrame(curves)
        fig = plot_curves(
            history,
            "step",
            {
                "loss": ["train/loss", "val/loss", "test/loss"],  # val/: with early stopping
                "loss terms (train)": ["train/nll_trans", "train/nll_rot", "train/nll_gripper"],
                "teacher-forced DTW-MT": ["train/dtw_mt_tf", "test/dtw_mt_tf"],
            },
            reports / "figures" / "report" / "decoder_curves.png",
        )
        s = Section("Decoder (RNN-MDN) training")
        s.text.append(
            "Loss (Equation 3-15, per predicted step) and its terms, and the DTW-MT of the "
            "teacher-forced predictions, per epoch, of the main model. Training stops once the "
            "validation loss (val/loss: groups held out of the training pairs) has not improved for "
            "train_decoder.patience epochs, and keeps its best epoch; the test loss is drawn, never used."
        )
        s.figures.append(("decoder curves", fig))
        if dec:
            per_variant = {
                label: {k.split("/")[1]: dec[k] for k in dec if k.startswith("final/") and k.endswith(f"/{key}")}
                for label, key in (
                    ("parameters", "parameters"),
                    ("kept epoch", "best_epoch"),
                    ("epochs run", "epochs_run"),
                )
            }
            s.tables.append(("per context variant", pd.DataFrame(per_variant).T.dropna(how="all")))
        out.append(s)
    t12 = _csv(tables / "table_5_1_2.csv", index_col=0)
    if t12 is not None:
        s = Section("Tables 5-1 and 5-2: hallucinated trajectories")
        s.text.append(
            "Per initial gripper status, hallucinated trajectories (the model without context) beside "
            "the training and test demonstrations. Thesis figures quoted from its Tables 5-1 and 5-2."
        )
        s.tables.append(("Table 5-1", beside_thesis(t12, "table_5_1")))
        s.tables.append(("Table 5-2", beside_thesis(t12, "table_5_2")))
        s.figures.append(("hallucinated trajectories", reports / "figures" / "decoder" / "hallucinated.png"))
        out.append(s)
    s = Section("Tables 5-3 to 5-5: synthesis on the test pairs")
    s.text.append(
        "Generated trajectories start at the expert's start pose (5-3) or the nearest neighbour's "
        "(5-4); accuracy is the share with DTW-MT < 10. Table 5-5: mean absolute difference of the "
        "open / close / hold shares against the expert. Thesis figures quoted from its tables."
    )
    for name, label in (("table_5_3", "Table 5-3"), ("table_5_4", "Table 5-4"), ("table_5_5", "Table 5-5")):
        t = _csv(tables / f"{name}.csv", index_col="model")
        if t is not None:
            s.tables.append((label, beside_thesis(t, name)))
    s.figures.append(
        (
            "expert (black), generated (blue), nearest neighbour (green)",
            reports / "figures" / "decoder" / "synthesis.png",
        )
    )
    if s.tables:
        out.append(s)
    return out


def ablation_section(reports: Path) -> Section | None:
    t = _csv(reports / "ablations.csv")
    if t is None:
        return None
    s = Section("Ablations")
    keep = [c for c in t.columns if not c.startswith(("train/nll", "test/nll")) and c != "status"]
    s.text.append(
        f"One short decoder training per ablation ({int(t['epochs'].iloc[0]) if 'epochs' in t else '?'} "
        "epochs each, fewer than the main run) on the training pairs less a validation share (by "
        "object), scored on the validation pairs (val/, where the choice is made) and, marked test/, "
        "on the test pairs: from the expert's start pose (dtw_mt) and from the nearest neighbour's "
        "(dtw_mt_from_nn), the first gripper status always the neighbour's."
    )
    if "val/dtw_mt_from_nn" in t and t["val/dtw_mt_from_nn"].notna().any():
        best = t.loc[t["val/dtw_mt_from_nn"].idxmin()]
        s.text.append(
            f"Chosen on validation (lowest val/dtw_mt_from_nn): **{best.get('ablation', '?')}** "
            f"(validation {best['val/dtw_mt_from_nn']:.2f}; its test score, "
            f"{best.get('test/dtw_mt_from_nn', float('nan')):.2f}, is reported, not used)."
        )
    # the columns that tell the ablations apart; every other one is in reports/ablations.csv
    shown = [
        c
        for c in (
            "ablation",
            "val/dtw_mt_from_nn",
            "test/dtw_mt_from_nn",
            "test/dtw_mt_ci_low_from_nn",
            "test/dtw_mt_ci_high_from_nn",
            "test/accuracy_from_nn",
            "test/interaction_translation_cm_from_nn",
            "val/dtw_mt",
            "test/dtw_mt",
            "run_id",
        )
        if c in keep
    ]
    s.text.append(f"The table shows {len(shown)} of its {len(t.columns)} columns; all are in reports/ablations.csv.")
    s.tables.append(("ablations", t[shown]))
    return s


def glance_section(reports: Path) -> Section | None:
    """The pipeline's summary numbers first (reports/summary.json, what `dvc exp show` shows), for a
    report without the cross-validated headline: the results before the data card."""
    numbers = summary_metrics(reports)
    if not numbers:
        return None
    s = Section("Results at a glance")
    s.text.append(
        "The pipeline's summary (reports/summary.json): the main decoder from the nearest neighbour's start "
        "(Table 5-4) against that neighbour, chance and standing still, on the test pairs of its single split "
        f"(DTW-MT, lower is better; accuracy = share below {ACCURACY_THRESHOLD_GENERATED:g}). The cross-validated "
        "evaluation with intervals is the real pipeline's (reports/real/report.md)."
    )
    s.tables.append(("summary", pd.DataFrame({"number": list(numbers), "value": list(numbers.values())})))
    return s


def headline_section(
    reports: Path, evaluate: EvaluateConfig, title: str = "Headline: cross-validated evaluation"
) -> Section | None:
    """The headline table of the crossval/headline stages, both protocols, with intervals."""
    table = _csv(reports / "headline.csv")
    if table is None:
        return None
    s = Section(title)
    n_folds, n_pairs = int(table["n_folds"].max()), int(table[table.metric == "dtw_mt"]["n_pairs"].max())
    s.text.append(
        f"Every method on the same {n_pairs} test pairs, pooled over {n_folds} grouped folds (no group of pairs in two "
        "folds, and no fold learns from a copy of a held-out demonstration): mean and 95% percentile-bootstrap "
        f"interval over pairs. The headline metric is **{HEADLINE_METRIC}**, DTW-MT with the expert's distance "
        "weights only (the published DTW-MT, `dtw_mt`, weighs both trajectories, so an answer far from the part "
        "costs almost nothing), and **success**: the answer's interaction pose (its waypoint closest to the part) "
        f"within {SUCCESS_TRANSLATION_CM:g} cm and {SUCCESS_ROTATION_DEG:g} degrees of the expert's and "
        f"{HEADLINE_METRIC} below {SUCCESS_DTW_MT:g}. **Fair protocol** (the headline): a method sees only the test "
        "pair's point cloud and instruction and the training data; its start waypoint is the retrieved nearest "
        "neighbour's. **Thesis protocol** (Table 5-3 as published): the expert's start pose is given. Floors: "
        "stand_still, chance, nn_replay, knn_medoid, raw_feature_nn, raw_pool_mbr, dme_nn; answers that game a "
        f"metric: hover_far (a constant pose {FAR_M:g} m from the part), stand_still_far (the start pushed out to "
        f"{FAR_M:g} m), raw_pool_mbr_x2 / _x3 (the pool pick scaled away from the part); the control "
        f"random_replay_rmbr ({evaluate.control_candidates} random training demonstrations replayed from the pool "
        "pick's start, the one the pool agrees with most); "
        "ceilings: oracle_retrieval, same_pair (every two distinct demonstrations of a pair) and same_pair_medoid "
        "(the other demonstrations against the expert: a lower bound). generator_chosen is, in each fold, the "
        "generator that fold's own validation pairs chose; the pool size and temperature, the DME snapshot, early "
        "stopping and the sampling bias were chosen there too."
    )
    for protocol in ("fair", "thesis"):
        if (table.protocol == protocol).any():
            s.tables.append((f"{protocol} protocol", wide(table, protocol)))
            for metric in (HEADLINE_METRIC, "dtw_mt"):
                diff = table[(table.protocol == protocol) & (table.metric == f"{metric}_paired_diff")]
                if len(diff):
                    base = best_of(table, protocol, COMPETITORS, metric)
                    d = diff[["method", "mean", "ci_low", "ci_high", "n_pairs"]].set_index("method").round(3)
                    s.tables.append(
                        (
                            f"{protocol} protocol: {metric} of each generator minus {base} (the best of every "
                            "retrieval baseline and random_replay_rmbr), per pair; an interval below 0 means better",
                            d,
                        )
                    )
    val = _csv(reports / "validation.csv")
    if val is not None:
        v = val[val.metric == HEADLINE_METRIC].sort_values("mean")
        s.tables.append(
            (
                f"validation pairs (fair protocol, where choices are made): {HEADLINE_METRIC}",
                v[["method", "mean", "ci_low", "ci_high", "n_pairs"]].set_index("method").round(3),
            )
        )
    choices = []
    for f in sorted((reports / "crossval").glob("fold_*/choices.json")):
        for model, ch in read_json(f, stage="crossval").items():
            if not isinstance(ch, dict) or model in ("copies", "pool"):
                continue
            by_bias = ch.get("val_by_bias") or {}
            choices.append(
                {
                    "fold": f.parent.name,
                    "model": model,
                    "kept (decoder epoch / DME step)": ch.get("best_epoch", ch.get("encoder_best_step")),
                    "epochs run": ch.get("epochs_run"),
                    "bias": ch.get("bias"),
                    "validation score": ch.get("encoder_val_nn_dtw_mt", min(by_bias.values(), default=None)),
                }
            )
    if choices:
        s.tables.append(("choices made on validation, per fold", pd.DataFrame(choices).set_index(["fold", "model"])))
    s.figures.append(("headline, fair protocol", reports / "figures" / "headline.png"))
    return s


def decoding_text(start: str, selection: str, n: int) -> str:
    """How a decoding answers, in words, from its own settings (evaluate.decodings)."""
    pick = {
        "none": f"every one of {n} samples, scored as a set",
        "self": f"the medoid of {n} samples (minimum Bayes risk among them)",
        "pool": f"of {n} samples the one the retrieved pool agrees with most",
    }[selection]
    return f"{pick}, " + ("from the DME neighbour's start" if start == "nn" else "from the retrieved pool's pick")


def how_it_answers(method: str, evaluate: EvaluateConfig) -> str:
    """The generator ``method`` (a headline row) in words, with the counts the params file gave it."""
    f = evaluate.flow
    flows = {
        "flow_mbr": f"whole-trajectory flow on raw features; the medoid of {f.mbr_candidates} samples (no retrieval)",
        "flow_rmbr": f"whole-trajectory flow on raw features; of {f.rmbr_candidates} samples the one the retrieved "
        "pool agrees with most",
    }
    if method == CHOSEN:
        return "each fold's validation choice"
    if method in flows:
        return flows[method]
    if not method.startswith("rnn_mdn_"):
        return "competitor"
    variant, _, name = method[len("rnn_mdn_") :].partition("_")
    decodings = {d.name: d for d in evaluate.decodings}
    if not name:
        how = f"{decoding_text('nn', 'none', evaluate.n_samples)} (the thesis)"
    elif name in decodings:
        d = decodings[name]
        how = decoding_text(d.start, d.selection, d.n_candidates)
    else:
        how = name
    return f"{CONTEXT_TEXT.get(variant, variant)}: {how}"


CONTEXT_TEXT = {
    "none": "no context",
    "full": "DME embedding + start pose",
    "guided": "DME embedding + start pose + the pool pick's trajectory",
}


def verdict_text(v: dict, metric: str) -> str:
    """One comparison of target.json in words: the report's sentence, the headline stage's line."""
    direction = "lower" if v["reduction"] >= 0 else "higher"
    return (
        f"on {metric}, against {v['competitor']} ({v['competitor_mean']:.2f}): {v['model']:.2f}, "
        f"{abs(100 * v['reduction']):.1f}% {direction}, paired difference "
        f"{v['paired_diff']:.2f} [{v['paired_ci'][0]:.2f}, {v['paired_ci'][1]:.2f}] (target: interval below 0): "
        f"**{'met' if v['met'] else 'not met'}**"
    )


def generator_section(reports: Path, evaluate: EvaluateConfig) -> Section | None:
    """Every generator row beside the competitors it must beat, with its validation score
    (where it was chosen), and the verdict on the generator issue's target."""
    table, val = _csv(reports / "headline.csv"), _csv(reports / "validation.csv")
    target = _json(reports / "target.json")
    if table is None or val is None or not target or HEADLINE_METRIC not in target:
        return None
    fair = table[table.protocol == "fair"]
    head, pub = target[HEADLINE_METRIC], target["dtw_mt"]
    keep = [m for m in fair.method.unique() if is_generator(m)] + [head["competitor"], pub["competitor"]]

    def cell(frame, method, metric):
        r = frame[(frame.method == method) & (frame.metric == metric)]
        return "" if r.empty else f"{r['mean'].iloc[0]:.2f} [{r.ci_low.iloc[0]:.2f}, {r.ci_high.iloc[0]:.2f}]"

    rows = []
    for m in dict.fromkeys(keep):
        how = how_it_answers(m, evaluate)
        rows.append(
            {
                "method": m,
                "how it answers": how,
                f"validation {HEADLINE_METRIC}": cell(val, m, HEADLINE_METRIC),
                f"test {HEADLINE_METRIC}": cell(fair, m, HEADLINE_METRIC),
                "test success": cell(fair, m, "success"),
                "test dtw_mt": cell(fair, m, "dtw_mt"),
                "interaction cm": cell(fair, m, "interaction_translation_cm"),
                f"minus {head['competitor']}": cell(fair, m, f"{HEADLINE_METRIC}_paired_diff"),
            }
        )
    s = Section("Beyond the thesis: generators against retrieval and the generator-free control")
    chosen = ", ".join(f"fold {k}: {v.get('generator_chosen')}" for k, v in sorted(target.get("folds", {}).items()))
    inter = target["interaction_translation_cm"]
    s.text.append(
        f"generator_chosen is each fold's own validation choice ({chosen}). On the test pairs (fair protocol), "
        f"{verdict_text(head, HEADLINE_METRIC)}; {verdict_text(pub, 'the published dtw_mt')}. Its interaction pose "
        f"is {inter['model']:.1f} cm from the expert's against {inter['retrieval_mean']:.1f} cm for "
        f"{inter['retrieval']} (target: no worse): **{'met' if inter['met'] else 'not met'}**."
    )
    s.tables.append(
        (
            "generators and the competitors they must beat (fair protocol, 95% intervals)",
            pd.DataFrame(rows).set_index("method"),
        )
    )
    return s


def build_sections(
    root: Path,
    reports: Path,
    runs: pd.DataFrame,
    params_text: str,
    params_name: str,
    evaluate: EvaluateConfig,
) -> list[Section]:
    sections = [
        s
        for s in [
            headline_section(reports, evaluate) or glance_section(reports),
            generator_section(reports, evaluate),
            data_section(reports),
            *encoder_sections(reports),
            *decoder_sections(reports),
            ablation_section(reports),
        ]
        if s is not None
    ]
    prov = Section("Provenance")
    prov.text.append(
        "The MLflow run, git commit and data source behind each stage's numbers (each stage records the "
        f"run that wrote its outputs in reports/runs/); the values every stage ran with are {params_name} "
        "below (plus the group defaults in conf/)."
    )
    prov.tables.append(("runs", runs))
    prov.code = params_text
    sections.append(prov)
    return sections
