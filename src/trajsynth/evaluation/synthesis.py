"""The synthesis evaluation of thesis Sections 5-4-2 and 5-5-3: Tables 5-1 to 5-5.

Every generated, retrieved and expert trajectory is compared at the decoder's resolution
(25 waypoints, absolute poses). A test pair's expert is its optimal demonstration (a held-out
demonstration: the whole pair is in the test split). Generated trajectories are stochastic,
so each test pair gets ``n_samples`` of them and the tables average over pairs and samples.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch

from ..data.records import GRIPPER, GRIPPER_STATES, POSE
from ..inference.generator import Generator
from ..metrics import dtw_mt, gripper_share_difference, trajectory_table
from ..models.decoder import build_context
from ..models.sampling import sample_trajectories
from . import methods
from .scoring import score_set
from .statistics import mean_ci


def statistics_rows(trajs: np.ndarray, source: str) -> pd.DataFrame:
    """Tables 5-1 and 5-2: per initial gripper status, mean percentages, transitions, motion."""
    table = trajectory_table(trajs)
    groups = table.groupby("initial_gripper")
    rows = groups.mean().reindex(GRIPPER_STATES).dropna(how="all")  # the thesis's row order
    rows.insert(0, "n", groups.size())  # aligned on the status
    rows.index = [f"{status} ({source})" for status in rows.index]
    return rows


def hallucination_tables(
    gen: Generator, train: np.ndarray, test: np.ndarray, n: int, bias: float, seed: int
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """Tables 5-1 and 5-2: hallucinated trajectories per initial status beside train and test."""
    samples = {s: gen.hallucinate(n, s, bias=bias, seed=seed + k) for k, s in enumerate(GRIPPER_STATES)}
    sampled = pd.concat([statistics_rows(samples[s], "sampled") for s in GRIPPER_STATES])
    table = pd.concat([sampled, statistics_rows(train, "train"), statistics_rows(test, "test")])
    return table, samples


def summary_row(model: str, candidate_sets, expert: np.ndarray) -> dict:
    """One row of Tables 5-3 / 5-4: mean DTW-MT with its 95% bootstrap interval over the pairs,
    accuracy, and the interaction-pose errors that standing still cannot game.
    ``candidate_sets``: (n, T, 10) one trajectory per pair or (n, S, T, 10) samples."""
    sets = np.asarray(candidate_sets)
    sets = sets[:, None] if sets.ndim == 3 else sets  # (n, S, T, 10)
    per = pd.DataFrame([score_set(c, e) for c, e in zip(sets, expert)])  # one row per pair
    mean, lo, hi, _ = mean_ci(per["dtw_mt"])
    return {
        "model": model,
        "dtw_mt": mean,
        "dtw_mt_ci_low": lo,
        "dtw_mt_ci_high": hi,
        "accuracy": float(per["accuracy"].mean()),
        "interaction_translation_cm": float(per["interaction_translation_cm"].mean()),
        "interaction_rotation_deg": float(per["interaction_rotation_deg"].mean()),
    }


def score_generator(
    gen: Generator,
    traj25: np.ndarray,
    embedding: np.ndarray,
    expert_ids: np.ndarray,
    nn_ids: np.ndarray,
    *,
    n_samples: int,
    bias: float,
    seed: int,
) -> dict[str, float]:
    """One generator on n pairs, both ways of Tables 5-3 / 5-4: from the expert's start pose
    (``dtw_mt``, ``accuracy``) and from the nearest neighbour's (``..._from_nn``)."""
    expert, nn = traj25[expert_ids], traj25[nn_ids]
    out = {}
    for suffix, start in (("", methods.start_waypoints("thesis", nn, expert)), ("_from_nn", nn[:, 0])):
        g = gen.generate(
            embedding, start[:, POSE], np.argmax(start[:, GRIPPER], 1), n_samples=n_samples, bias=bias, seed=seed
        )
        row = summary_row(gen.variant, g, expert)
        out.update({f"{k}{suffix}": v for k, v in row.items() if k != "model"})
    return out


def synthesis_tables(
    generators: dict[str, Generator],
    main: str,
    traj25: np.ndarray,
    embedding: np.ndarray,
    expert_ids: np.ndarray,
    nn_ids: np.ndarray,
    chance_ids: np.ndarray,
    *,
    n_samples: int,
    bias: float,
    seed: int,
) -> dict:
    """Tables 5-3, 5-4 and 5-5 on the test pairs, each with its floors.

    ``embedding`` (n, M) of the n test pairs; ``expert_ids`` / ``nn_ids`` (n,) demonstration
    indices into ``traj25``; ``chance_ids`` (n, draws) random training demonstrations.
    ``generators`` holds a decoder per context variant; ``main`` names "our RNN model".
    Table 5-3 is the thesis protocol (the expert's start pose is given: it sees part of the
    answer); Table 5-4 starts from the nearest neighbour's. In both the first gripper status
    is the nearest neighbour's, never the expert's, and the floors stand beside the models:
    the start waypoint held still, and the nearest neighbour replayed from that start.
    """
    expert, nn = traj25[expert_ids], traj25[nn_ids]
    T = traj25.shape[1]
    start_expert = methods.start_waypoints("thesis", nn, expert)
    start_nn = methods.start_waypoints("fair", nn)
    rows_53, generated = [], {}
    for k, (variant, gen) in enumerate(generators.items()):
        g = gen.generate(
            embedding,
            start_expert[:, POSE],
            np.argmax(start_expert[:, GRIPPER], 1),
            n_samples=n_samples,
            bias=bias,
            seed=seed + k,
        )
        rows_53.append(summary_row(variant, g, expert))
        generated[variant] = g
    rows_53.append(summary_row("stand_still", methods.stand_still(start_expert, T), expert))
    rows_53.append(summary_row("nn_replay", methods.replay(nn, start_expert), expert))
    table_53 = pd.DataFrame(rows_53)

    rows_54 = [
        summary_row("nearest_neighbour", nn, expert),
        summary_row("stand_still", methods.stand_still(start_nn, T), expert),
    ]
    from_nn = {}
    for k, variant in enumerate(dict.fromkeys(["none", main])):
        if variant not in generators:
            continue
        g = generators[variant].generate(
            embedding,
            start_nn[:, POSE],
            np.argmax(start_nn[:, GRIPPER], 1),
            n_samples=n_samples,
            bias=bias,
            seed=seed + 100 + k,
        )
        rows_54.append(summary_row(f"rnn_{variant}", g, expert))
        from_nn[variant] = g
    table_54 = pd.DataFrame(rows_54)

    chance = traj25[chance_ids]  # (n, draws, T, 10)
    rows_55 = [
        ("chance", gripper_share_difference(chance, expert)),
        ("nearest_neighbour", gripper_share_difference(nn, expert)),
    ]
    rows_55 += [(f"rnn_{v}", gripper_share_difference(g, expert)) for v, g in from_nn.items()]
    table_55 = pd.DataFrame([{"model": m, **dict(zip(GRIPPER_STATES, d))} for m, d in rows_55])
    return {
        "table_5_3": table_53,
        "table_5_4": table_54,
        "table_5_5": table_55,
        "generated": generated,
        "from_nn": from_nn,
        "expert": expert,
        "nn": nn,
    }


def synthesis_panels(
    gen: Generator, ds, ctx, sel, emb, expert, nn, *, n_figures: int, bias: float, seed: int
) -> list[dict]:
    """Figures 5-20 to 5-25: ``n_figures`` test pairs (evenly spread over ``sel``), each its expert,
    a generated trajectory from the expert's start pose and the nearest neighbour, with the
    mixtures' means and weights (:func:`trajsynth.plots.trajectories.plot_synthesis` draws them)."""
    k = min(n_figures, len(sel))
    if k == 0:
        return []
    pick = np.linspace(0, len(sel) - 1, k).round().astype(int)
    exp_traj = ds.traj25[expert[pick]]
    context = None
    if gen.variant != "none":
        context = build_context(
            torch.as_tensor(emb[pick]),
            torch.as_tensor(exp_traj[:, 0, POSE], dtype=torch.float32),
            gen.variant,
            embedding_dim=emb.shape[1],
        ).numpy()
    first = np.argmax(ds.traj25[nn[pick], 0, GRIPPER], axis=1)  # the retrieved status, never the expert's
    out = sample_trajectories(
        gen.model,
        k,
        gen.steps,
        context=context,
        start_pose=exp_traj[:, 0, POSE],
        first_gripper=first,
        norm_mean=ds.norm_mean,
        norm_std=ds.norm_std,
        bias=bias,
        seed=seed,
    )
    panels = []
    for i, p in enumerate(pick):
        pair = ctx.pairs.iloc[sel[p]]
        g = out["trajectories"][i]
        title = (
            f"{pair['instruction'] or 'pair ' + str(sel[p])}\nDTW-MT generated {dtw_mt(g, exp_traj[i]):.2f}, "
            f"NN {dtw_mt(ds.traj25[nn[p]], exp_traj[i]):.2f}"
        )
        panels.append(
            {
                "title": title,
                "expert": exp_traj[i],
                "generated": g,
                "nn": ds.traj25[nn[p]],
                "means": out["means"][i],
                "weights": out["mean_weights"][i],
            }
        )
    return panels
