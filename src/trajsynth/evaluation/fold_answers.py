"""Every method's answers to a fold's pairs under a protocol: the floors, the retrieval
baselines, the control, each generator's decodings; and each decoding's sampling bias, chosen
on the validation pairs."""

from __future__ import annotations

import numpy as np

from ..data.processed import ProcessedDataset
from ..inference.decoding import Decoding, decode_many
from ..inference.flow import DECODINGS as FLOW_DECODINGS
from ..inference.flow import FlowGenerator, flow_answers
from ..inference.generator import Generator
from ..inference.selection import mbr_index
from . import methods
from .fold_retrieval import Retrieval
from .folds import FoldSettings
from .scoring import HEADLINE_METRIC, score_method


def random_replay_rmbr(t25: np.ndarray, r: Retrieval, start: np.ndarray, pool_trajs: list[np.ndarray]) -> np.ndarray:
    """(n, T, 10) the control: each pair's random training demonstrations replayed from
    ``start`` (n, 10) and, of them, the one its retrieved pool agrees with most (pool MBR)."""
    out = []
    for i, demos in enumerate(r.random_demos):
        replays = methods.replay(t25[demos], np.repeat(start[i : i + 1], len(demos), axis=0))
        out.append(replays[mbr_index(replays, pool_trajs[i], r.pool_weights[i])])
    return np.stack(out)


def answers(
    ds: ProcessedDataset,
    r: Retrieval,
    pair_emb: np.ndarray,
    generators: dict[str, Generator],
    bias: dict[str, float],
    s: FoldSettings,
    protocol: str,
    expert_traj: np.ndarray | None = None,
    *,
    seed: int,
    flow: FlowGenerator | None = None,
) -> dict[str, np.ndarray]:
    """Every method's trajectories for n pairs under ``protocol``; reads demonstrations of the
    pairs themselves only for the ``thesis`` protocol's start pose (``expert_traj``). The flow
    (``flow``, rows ``flow_*``) takes no start pose: it answers alike under both protocols
    (:func:`run_fold` gives the thesis protocol the fair protocol's flow answers)."""
    t25 = ds.traj25
    nn = t25[r.nn]
    start = methods.start_waypoints(protocol, nn, expert_traj)
    pool_start = methods.start_waypoints(protocol, t25[r.pool_mbr], expert_traj)
    pool_trajs = [t25[p] for p in r.pool]
    out = {
        "stand_still": methods.stand_still(start, t25.shape[1]),
        "nn_replay": methods.replay(nn, start),
        "dme_nn": nn,
        "knn_medoid": t25[r.knn_medoid],
        "raw_feature_nn": t25[r.raw_nn],
        "raw_pool_mbr": t25[r.pool_mbr],
        "chance": t25[r.chance],
        "hover_far": methods.hover_far(len(nn), t25.shape[1], r.far_direction),
        "stand_still_far": methods.stand_still(methods.pushed_out(start), t25.shape[1]),
        **{f"raw_pool_mbr_x{f:g}": methods.scaled_away(t25[r.pool_mbr], f) for f in methods.SCALES},
        "random_replay_rmbr": random_replay_rmbr(t25, r, pool_start, pool_trajs),
    }
    if flow is not None:
        for j, name in enumerate(FLOW_DECODINGS):
            out[name] = flow_answers(
                flow, name, r.raw_feats, pool_trajs, r.pool_weights, s.flow, noise_scale=bias[name], seed=seed + 500 + j
            )
    starts = {"nn": start, "pool": pool_start}
    decoded = {}
    for k, (variant, gen) in enumerate(generators.items()):
        decoded.update(
            decode_many(
                gen,
                [(f"rnn_mdn_{name}", d, bias[name]) for name, d in generator_decodings(variant, s)],
                pair_emb,
                starts,
                pool_trajs,
                r.pool_weights,
                seed=seed + 100 * k,
                **_guide(gen, t25, r),
            )
        )
    # every variant's thesis samples first, then the decodings (the tables' row order)
    out.update({f"rnn_mdn_{v}": decoded.pop(f"rnn_mdn_{v}") for v in generators})
    return {**out, **decoded}


def generator_decodings(variant: str, s: FoldSettings) -> list[tuple[str, Decoding]]:
    """``variant``'s rows (without ``rnn_mdn_``) and how each answers: the thesis's ``n_samples``
    samples from the nearest neighbour's start (row ``<variant>``), then every ``s.decodings``."""
    plain = Decoding("samples", start="nn", selection="none", n_candidates=s.evaluate.n_samples)
    return [(variant, plain), *((f"{variant}_{d.name}", d) for d in s.decodings)]


def _guide(gen, t25: np.ndarray, r: Retrieval) -> dict:
    """A guided generator's extra argument: the pool pick of every pair (retrieved, never the expert)."""
    return {"guide": t25[r.pool_mbr]} if getattr(gen, "guided", False) else {}


def choose_biases(
    variant: str,
    gen: Generator,
    ds: ProcessedDataset,
    r: Retrieval,
    pair_emb: np.ndarray,
    experts: np.ndarray,
    s: FoldSettings,
) -> dict[str, tuple[float, dict]]:
    """For each of ``variant``'s rows (:func:`generator_decodings`), the sampling bias of
    ``s.evaluate.bias_grid`` with the lowest mean headline metric on the validation pairs (fair
    protocol), and the mean at every bias: ``{row: (bias, {bias: mean})}``."""
    decodings = generator_decodings(variant, s)
    starts = {"nn": methods.start_waypoints("fair", ds.traj25[r.nn])}
    starts["pool"] = methods.start_waypoints("fair", ds.traj25[r.pool_mbr])
    pool_trajs = [ds.traj25[p] for p in r.pool]
    val: dict[str, dict[float, float]] = {name: {} for name, _ in decodings}
    for b in s.evaluate.bias_grid:
        answers_at = decode_many(
            gen,
            [(name, d, b) for name, d in decodings],
            pair_emb,
            starts,
            pool_trajs,
            r.pool_weights,
            seed=s.seed,
            **_guide(gen, ds.traj25, r),
        )
        for name, g in answers_at.items():
            scores = score_method(g, ds.traj25[experts], range(len(experts)), "m", "fair")
            val[name][float(b)] = float(scores.loc[scores.metric == HEADLINE_METRIC, "value"].mean())
    return {name: (min(v, key=v.get), v) for name, v in val.items()}
