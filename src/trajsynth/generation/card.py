"""The model card logged beside the MLflow model: training data, scores with their floors,
ceilings and intervals, intended use and limits."""

from __future__ import annotations

import pandas as pd

from .bundle import ModelBundle
from .generate import MAX_DRAWS, max_answers


def model_card(
    bundle: ModelBundle, scores: pd.DataFrame, *, scores_from: str, row: str, commit: str, profile: str = "none"
) -> str:
    """Markdown. ``scores``: columns method, dtw_mt, ci_low, ci_high, accuracy (one row per
    method, the packaged recipe's row named ``row``); ``scores_from`` says which evaluation;
    ``profile``: the profile (conf/profile) the pipeline ran with, "none" for the full sizes."""
    t, d = bundle.trained_on, bundle.decoding
    most = max_answers(d, bundle.max_samples)  # the work cap binds before package.max_samples with many candidates
    bound = (
        ""
        if most == bundle.max_samples
        else f" with these defaults ({MAX_DRAWS} samples drawn per request at most; package.max_samples is"
        f" {bundle.max_samples})"
    )
    flow = d.generator == "flow"
    what = (
        "a flow-matching model that generates all 25 waypoints at once in the part's frame, conditioned on"
        " the point cloud's occupancy grid and the instruction's bag of words (`trajsynth.models.flow`), each"
        " answer the one of its samples the retrieved training demonstrations agree with most"
        if flow and d.selection == "pool"
        else "a flow-matching model that generates all 25 waypoints at once in the part's frame, conditioned on"
        " the point cloud's occupancy grid and the instruction's bag of words (`trajsynth.models.flow`)"
        if flow
        else 'a Deep Multimodal Embedding encoder and an LSTM mixture-density decoder (thesis "Generating'
        ' Robotic Manipulation Trajectories with Neural Networks"), with retrieval-based starting and selection'
    )
    lines = [
        f"# Model card: trajsynth ({bundle.source} data)",
        "",
        "Generates robot manipulation trajectories (gripper status, position, orientation, 25 waypoints)"
        f" for an object part's point cloud and a natural-language instruction: {what}.",
        "",
        *(
            [
                f"**Trained with profile {profile}** (conf/profile/{profile}.yaml): toy sizes for a quick look,"
                " not a model to use; its scores below are no result.",
                "",
            ]
            if profile != "none"
            else []
        ),
        "## Training data",
        f"- Source: `{bundle.source}`; {t.get('train_pairs', '?')} training pairs with"
        f" {t.get('train_demos', '?')} demonstrations (the pipeline's training split; data hash"
        f" `{str(t.get('data_hash', '?'))[:12]}`).",
        f"- Default generator `{d.generator}`"
        + (" (the thesis's RNN-MDN is bundled beside it: `generator=rnn_mdn`)" if flow else "")
        + f"; decoder variant `{bundle.generator.variant}`; code commit `{commit}`.",
        "",
        "## Decoding (defaults; each request may change them)",
        (
            f"- flow: selection `{d.selection}`, {d.n_candidates} candidates per answer, noise scale {d.noise_scale:g}"
            f"; RNN-MDN: start `{d.start}`, bias {d.bias:g}; at most {most} trajectories per request{bound}."
            if flow
            else f"- start `{d.start}`, selection `{d.selection}`, {d.n_candidates} candidates per answer,"
            f" bias {d.bias:g}; at most {most} trajectories per request{bound}."
        ),
        "",
        "## How well it does",
        f"{scores_from} DTW-MT is the thesis's trajectory distance (lower is better; accuracy = share"
        " below 10). Floors and ceilings are in the same table; intervals are 95% bootstrap intervals.",
        "",
    ]
    extra = [m for m in ("dtw_mt_expert", "success", "interaction_translation_cm") if m in scores.columns]
    if extra:
        lines[-1] += (
            " `dtw_mt_expert` is DTW-MT with the expert's weights only and `success` the share that reaches the"
            " expert's interaction pose (docs/evaluation.md): the published DTW-MT rewards staying away from the part."
        )
        lines.append("")
    lines += [
        "| method | DTW-MT | 95% interval | accuracy |" + "".join(f" {m} |" for m in extra),
        "| --- | --- | --- | --- |" + " --- |" * len(extra),
    ]
    for r in scores.itertuples():
        name = f"**{r.method}** (this recipe)" if r.method == row else r.method
        cells = "".join(f" {getattr(r, m):.2f} |" for m in extra)
        lines.append(f"| {name} | {r.dtw_mt:.2f} | [{r.ci_low:.2f}, {r.ci_high:.2f}] | {r.accuracy:.3f} |{cells}")
    lines += [
        "",
        "## Intended use",
        "- Proposing candidate trajectories for a part and an instruction like those of Robobarista"
        " (levers, knobs, buttons, handles of household appliances), for a planner or a person to check.",
        "- Research on learning from demonstration: a baseline with its floors and ceilings.",
        "",
        "## Limits",
        "- No collision checking and no robot dynamics or kinematics: a trajectory may be unreachable or unsafe.",
        "- Trajectories are in the object part's frame (metres, quaternions x y z w), not the robot's.",
        (
            "- Parts and instructions far from the training data get what the model knows of the nearest ones,"
            " with no warning; the flow gives no likelihood to tell them apart (`log_likelihood` is empty)."
            if flow
            else "- Answers start from a retrieved training demonstration's first waypoint; parts and instructions"
            " far from the training data get the nearest thing the model knows, with no warning."
        ),
        "- The DME export model takes the export's grid and bag-of-words rows only: its vocabulary was not exported.",
        "- The waypoint closest to the part can land centimetres from the expert's (`interaction_translation_cm`"
        " in the report and the table above): review a trajectory before a robot executes it.",
        "- Served and loaded on the CPU; `trajsynth-generate device=cuda` runs it on a GPU (not tested on one).",
    ]
    return "\n".join(lines) + "\n"
