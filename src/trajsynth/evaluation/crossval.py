"""One fold of the cross-validated evaluation: train on the fold's training pairs, choose on its
validation pairs, score every method on its test pairs under both protocols.

What each step may read (the fair protocol, checked by a test that replaces the test
demonstrations by NaN): training uses the training pairs' demonstrations, choices (the DME
snapshot, early stopping, the retrieved pool's size and temperature, the sampling bias, the
generator a user would deploy) the fold's own validation pairs'; test pairs contribute only
their point cloud and instruction until :func:`score_fold` compares the answers with their
demonstrations.

Copies (:mod:`trajsynth.data.copies`): a training demonstration that is a copy of a validation
or test demonstration, and a validation demonstration that is a copy of a test one, are left
out of the fold (:func:`fold_demos`), so no held-out expert can be looked up in training.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch

from ..config.schema import EvaluateConfig, FlowEvalConfig, TrainDecoderConfig, TrainEncoderConfig
from ..data.copies import copies_of, distinct
from ..data.preprocess import decoder_inputs
from ..data.processed import ProcessedDataset
from ..data.records import POSE, POSITION
from ..inference import retrieval
from ..inference.decoding import Decoding, decode_many
from ..inference.flow import DECODINGS as FLOW_DECODINGS
from ..inference.flow import FlowGenerator, flow_answers
from ..inference.generator import Generator
from ..inference.selection import mbr_index
from ..metrics import dtw_mt, optimal_demos
from ..models.decoder import TrajectoryDecoder, TrajectoryDecoderConfig, build_context, context_dim_for
from ..models.encoder import DMEEncoder, DMEEncoderConfig
from ..progress import Stopwatch
from ..training.decoder_training import train_decoder
from ..training.encoder_training import EncoderData, train_encoder
from ..training.flow_training import fit_flow
from . import methods
from .baselines import chance_baseline
from .methods import CHOSEN
from .scoring import HEADLINE_METRIC, pairwise_scores, score_method

logger = logging.getLogger(__name__)


@dataclass
class FoldSplit:
    fold: int
    train_pairs: np.ndarray
    val_pairs: np.ndarray
    test_pairs: np.ndarray
    # (D,) copy-set label of every demonstration (trajsynth.data.copies); None: no copies
    copy_labels: np.ndarray | None = None


def fold_demos(demo_pair: np.ndarray, split: FoldSplit) -> tuple[np.ndarray, np.ndarray]:
    """(training, validation) demonstration ids of the fold: the demonstrations of its training
    and validation pairs, less every copy of a demonstration held out from them (training loses
    the copies of validation and test demonstrations, validation those of test ones)."""
    train = _demos_of(demo_pair, split.train_pairs)
    val = _demos_of(demo_pair, split.val_pairs)
    if split.copy_labels is None:
        return train, val
    test = _demos_of(demo_pair, split.test_pairs)
    val = np.setdiff1d(val, copies_of(split.copy_labels, test))
    train = np.setdiff1d(train, copies_of(split.copy_labels, np.concatenate([val, test])))
    return train, val


@dataclass
class FoldSettings:
    """What a fold trains and how it chooses: the ``evaluate`` section of the params file as it
    is, the models the fold builds, and the fold's own seed and device."""

    evaluate: EvaluateConfig
    encoder: DMEEncoderConfig
    encoder_training: TrainEncoderConfig  # iterations = evaluate.encoder_iterations, the most a fold may run
    decoder: TrajectoryDecoderConfig  # context_dim is set per variant
    decoder_training: TrainDecoderConfig  # epochs = evaluate.max_epochs, the most a fold may run
    loss_weights: tuple[float, float, float]  # alpha, beta, gamma of Equation 3-15
    seed: int  # each fold's training is its own stochastic draw
    device: str  # where the fold's models train (a torch device name); they are scored on the CPU

    @property
    def pool_grid(self) -> list[tuple[int, float]]:
        """(pool_pairs, pool_temperature) candidates: each fold keeps the one its validation pairs
        score best with raw_pool_mbr (empty: evaluate.pool_pairs and pool_temperature, fixed)."""
        e = self.evaluate
        return [(int(p), float(t)) for p in e.pool_pairs_grid for t in e.pool_temperature_grid]

    @property
    def decodings(self) -> list[Decoding]:
        """The extra answers of every decoder variant (evaluate.decodings)."""
        return [Decoding(d.name, d.start, d.selection, d.n_candidates) for d in self.evaluate.decodings]

    @property
    def flow(self) -> FlowEvalConfig | None:
        """evaluate.flow when the fold also trains the whole-trajectory flow (rows flow_*), else None."""
        return self.evaluate.flow if self.evaluate.flow.enabled else None

    def with_pool(self, pool_pairs: int, pool_temperature: float) -> FoldSettings:
        """These settings with the retrieved pool's size and temperature replaced (a fold's choice)."""
        evaluate = dataclasses.replace(self.evaluate, pool_pairs=pool_pairs, pool_temperature=pool_temperature)
        return dataclasses.replace(self, evaluate=evaluate)


@dataclass
class FoldResult:
    scores: pd.DataFrame  # long: pair_id, method, protocol, metric, value
    choices: dict  # per model: best epoch, chosen bias, validation DTW-MT per bias
    val_scores: pd.DataFrame  # the same long table on the validation pairs (fair protocol)


def _demos_of(demo_pair: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.isin(demo_pair, pairs))


def optimal_among(dtw15: np.ndarray, demo_pair: np.ndarray, pairs: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """The optimal demonstration of each pair among ``candidates`` (dataset demo ids), reading
    only the candidates' block of the DTW-MT matrix."""
    candidates = np.asarray(candidates)
    local = optimal_demos(dtw15[np.ix_(candidates, candidates)], demo_pair[candidates], pairs)
    return np.where(local >= 0, candidates[np.maximum(local, 0)], -1)


def train_fold_encoder(
    ds: ProcessedDataset, dtw15: np.ndarray, split: FoldSplit, s: FoldSettings, log: Callable | None = None
) -> tuple[DMEEncoder, dict]:
    """The DME trained on the training pairs; of its snapshots (every ``eval_every`` steps) the
    one whose nearest neighbours are closest to the validation pairs' experts is kept (mean
    DTW-MT at 25 waypoints); training stops once ``s.evaluate.encoder_patience`` steps have passed
    without a better one. Only training and validation demonstrations enter."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, val_demos = fold_demos(demo_pair, split)
    known = np.union1d(train_demos, val_demos)
    local = {d: i for i, d in enumerate(known)}
    data = EncoderData(
        pc_grid=ds.pc_grid.astype(np.float32),
        bow=ds.bow.astype(np.float32),
        traj15=ds.traj15[known].astype(np.float32),
        demo_pair=demo_pair[known].astype(np.int64),
        train_pairs=np.asarray(split.train_pairs),
        test_pairs=np.asarray(split.val_pairs),
        train_demos=np.array([local[d] for d in train_demos]),
        test_demos=np.array([local[d] for d in val_demos]),
    )
    val_pairs = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    val_experts = ds.traj25[optimal_among(dtw15, demo_pair, val_pairs, val_demos)]
    torch.manual_seed(s.seed)
    model = DMEEncoder(s.encoder).to(s.device)
    best = {"val/nn_dtw_mt": math.inf, "step": 0, "state": None}

    def select(metrics: dict, step: int) -> None:
        if len(val_pairs):
            was_training = model.training
            model.eval()
            with torch.no_grad():
                pair_emb = model.embed_pairs(
                    torch.as_tensor(ds.pc_grid[val_pairs], dtype=torch.float32, device=s.device),
                    torch.as_tensor(ds.bow[val_pairs], dtype=torch.float32, device=s.device),
                )
                demo_emb = model.embed_trajs(
                    torch.as_tensor(ds.traj15[train_demos], dtype=torch.float32, device=s.device)
                )
                pair_emb, demo_emb = pair_emb.cpu().numpy(), demo_emb.cpu().numpy()
            model.train(was_training)
            nn = train_demos[retrieval.neighbours(pair_emb, demo_emb, 1)[:, 0]]
            metrics["val/nn_dtw_mt"] = float(np.mean([dtw_mt(a, b) for a, b in zip(ds.traj25[nn], val_experts)]))
            if metrics["val/nn_dtw_mt"] < best["val/nn_dtw_mt"]:
                best.update(
                    {
                        "val/nn_dtw_mt": metrics["val/nn_dtw_mt"],
                        "step": step,
                        "state": {k: v.detach().clone() for k, v in model.state_dict().items()},
                    }
                )
        if log is not None:
            log(metrics, step)

    def stale(step: int) -> bool:  # no better snapshot for encoder_patience steps: later ones rarely are
        return s.evaluate.encoder_patience > 0 and step - best["step"] >= s.evaluate.encoder_patience

    train_encoder(
        model,
        data,
        dtw15[np.ix_(known, known)],
        s.encoder_training,
        seed=s.seed,
        log_fn=select,
        progress=False,
        stop=stale,
    )
    if best["state"] is not None:
        model.load_state_dict(best["state"])
    return model.cpu().eval(), {"encoder_best_step": best["step"], "encoder_val_nn_dtw_mt": best["val/nn_dtw_mt"]}


def _contexts(emb: np.ndarray, start_pose: np.ndarray, variant: str) -> np.ndarray | None:
    if variant == "none":
        return None
    return build_context(
        torch.as_tensor(emb), torch.as_tensor(start_pose, dtype=torch.float32), variant, embedding_dim=emb.shape[1]
    ).numpy()


def train_fold_decoder(
    variant: str,
    ds: ProcessedDataset,
    pair_emb: np.ndarray,
    train_demos: np.ndarray,
    val_demos: np.ndarray,
    s: FoldSettings,
    log: Callable | None = None,
    guides: np.ndarray | None = None,
) -> tuple[Generator, dict]:
    """One RNN-MDN on the training demonstrations (offsets normalised with their statistics),
    early-stopped on the validation demonstrations' loss. ``guides`` (dataset demo ids, one per
    training then validation demonstration) makes it retrieval-conditioned: each demonstration's
    context also carries that retrieved trajectory."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    both = np.concatenate([train_demos, val_demos])
    inputs, mean, std = decoder_inputs(ds.traj25[both], np.arange(len(train_demos)))
    start = ds.traj25[both, 0, POSE]
    ctx = _contexts(pair_emb[demo_pair[both]], start, variant)
    gen = Generator(None, variant, mean, std, steps=ds.traj25.shape[1], guided=guides is not None)
    if guides is not None:
        g = gen.guide_features(ds.traj25[guides])  # (N, T * 10)
        ctx = g if ctx is None else np.concatenate([ctx, g], axis=1)
    n = len(train_demos)
    torch.manual_seed(s.seed)
    width = context_dim_for(variant, pair_emb.shape[1]) + (0 if guides is None else gen.steps * 10)
    model = TrajectoryDecoder(dataclasses.replace(s.decoder, context_dim=width)).to(s.device)
    alpha, beta, gamma = s.loss_weights
    final = train_decoder(
        model,
        inputs[:n],
        None if ctx is None else ctx[:n],
        inputs[n:],
        None if ctx is None else ctx[n:],
        s.decoder_training,
        alpha=alpha,
        beta=beta,
        gamma=gamma,
        seed=s.seed,
        patience=s.evaluate.patience,
        progress=False,
        log_fn=log,
    )
    return dataclasses.replace(gen, model=model.cpu().eval()), final


@dataclass
class Retrieval:
    """What retrieval answers for a set of pairs (demo indices into the dataset)."""

    nn: np.ndarray  # (n,) DME nearest neighbour
    knn_medoid: np.ndarray  # (n,)
    raw_nn: np.ndarray  # (n,)
    chance: np.ndarray  # (n, draws)
    pool: list[np.ndarray]  # n arrays of demo ids: the retrieved pool
    pool_weights: list[np.ndarray]  # n arrays, each summing to 1
    pool_mbr: np.ndarray  # (n,) the pool's weighted medoid
    random_demos: np.ndarray  # (n, control_candidates) random training demonstrations (the control)
    far_direction: np.ndarray  # (3,) the training demonstrations' mean start direction (hover_far)
    raw_feats: np.ndarray | None = None  # (n, F) the pairs' raw features (what the flow is conditioned on)


def retrieve(
    ds: ProcessedDataset,
    dtw15: np.ndarray,
    pairs: np.ndarray,
    pair_emb: np.ndarray,
    train_demo_emb: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> Retrieval:
    demo_pair = ds.demos["pair_id"].to_numpy()
    near = train_demos[retrieval.neighbours(pair_emb[pairs], train_demo_emb, s.evaluate.k)]  # (n, k) dataset demo ids
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]  # pairs with demonstrations
    nearest_pair = train_pairs[retrieval.raw_feature_nn(feats[pairs], feats[train_pairs])]
    raw_nn = optimal_among(dtw15, demo_pair, nearest_pair, train_demos)
    chance = train_demos[chance_baseline(len(pairs), len(train_demos), n_draws=s.evaluate.chance_draws, seed=s.seed)]
    pool, pool_w, pool_mbr = retrieved_pools(ds, pairs, train_demos, train_pairs, s)
    rng = np.random.default_rng(s.seed + 7)  # its own stream: the chance draws stay as they were
    return Retrieval(
        nn=near[:, 0],
        knn_medoid=methods.medoid(near, dtw15),
        raw_nn=raw_nn,
        chance=chance,
        pool=pool,
        pool_weights=pool_w,
        pool_mbr=pool_mbr,
        random_demos=train_demos[rng.integers(0, len(train_demos), size=(len(pairs), s.evaluate.control_candidates))],
        far_direction=ds.traj25[train_demos, 0][:, POSITION].mean(axis=0),
        raw_feats=feats[pairs],
    )


def retrieved_pools(
    ds: ProcessedDataset,
    pairs: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """For each of ``pairs``: the demonstrations of its ``pool_pairs`` raw-feature nearest
    ``train_pairs`` (dataset demo ids), their weights (each demo its pair's, summing to 1) and
    the pool's MBR pick (the member with the smallest weighted expert-weighted DTW-MT to the pool)."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    rows, pair_w = retrieval.raw_feature_neighbours(
        feats[pairs], feats[train_pairs], s.evaluate.pool_pairs, s.evaluate.pool_temperature
    )
    pool, pool_w = [], []
    for near_pairs, w in zip(train_pairs[rows], pair_w):
        members = train_demos[np.isin(demo_pair[train_demos], near_pairs)]
        weight = np.array([w[list(near_pairs).index(p)] for p in demo_pair[members]])  # each demo its pair's weight
        pool.append(members)
        pool_w.append(weight / weight.sum())
    pool_mbr = np.array([p[retrieval.pool_mbr_pick(ds.traj15[p], w)] for p, w in zip(pool, pool_w)], dtype=int)
    return pool, pool_w, pool_mbr


def choose_pool(
    ds: ProcessedDataset,
    val_pairs: np.ndarray,
    val_experts: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> tuple[FoldSettings, dict]:
    """The (pool_pairs, pool_temperature) of ``s.pool_grid`` whose ``raw_pool_mbr`` answers score
    best (mean headline metric) on the fold's validation pairs; ``s`` with it, and every score.
    An empty grid keeps ``s``'s values (fixed before any fold ran)."""
    if not s.pool_grid:
        return s, {}
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    val = {}
    for n_pairs, temperature in s.pool_grid:
        trial = s.with_pool(int(n_pairs), float(temperature))
        pick = retrieved_pools(ds, val_pairs, train_demos, train_pairs, trial)[2]
        scores = score_method(ds.traj25[pick], ds.traj25[val_experts], val_pairs, "raw_pool_mbr", "fair")
        val[f"{int(n_pairs)}/{float(temperature):g}"] = float(
            scores.query("metric == @HEADLINE_METRIC")["value"].mean()
        )
    best = min(val, key=val.get)  # the first of the grid on ties
    n_pairs, temperature = s.pool_grid[list(val).index(best)]
    chosen = s.with_pool(int(n_pairs), float(temperature))
    return chosen, {"pool_pairs": int(n_pairs), "pool_temperature": float(temperature), "val_by_setting": val}


def leave_pair_out_picks(ds: ProcessedDataset, train_demos: np.ndarray, train_pairs: np.ndarray, s: FoldSettings):
    """(len(train_demos),) the pool pick of each training demonstration's pair, retrieved from
    the *other* training pairs: a guided decoder trained on its own pair's pick could learn to copy."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    pick = {}
    for p in train_pairs:
        others = train_demos[demo_pair[train_demos] != p]
        pick[p] = retrieved_pools(ds, np.array([p]), others, train_pairs[train_pairs != p], s)[2][0]
    return np.array([pick[p] for p in demo_pair[train_demos]], dtype=int)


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
            val[name][float(b)] = float(scores.query("metric == @HEADLINE_METRIC")["value"].mean())
    return {name: (min(v, key=v.get), v) for name, v in val.items()}


def same_pair_scores(
    ds: ProcessedDataset, pairs: np.ndarray, copy_labels: np.ndarray | None, protocol: str
) -> pd.DataFrame:
    """The ``same_pair`` ceiling: for each pair, every two distinct demonstrations (copies left
    out), one scored against the other; NaN rows for a pair with fewer than two."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    labels = np.arange(len(demo_pair)) if copy_labels is None else copy_labels
    rows = []
    for p in pairs:
        own = distinct(labels, np.flatnonzero(demo_pair == p))
        for metric, value in pairwise_scores(ds.traj25[own]).items():
            rows.append((int(p), "same_pair", protocol, metric, value))
    return pd.DataFrame(rows, columns=["pair_id", "method", "protocol", "metric", "value"])


def score_fold(
    ds: ProcessedDataset,
    answers_by_protocol: dict[str, dict[str, np.ndarray]],
    pairs: np.ndarray,
    experts: np.ndarray,
    oracle_pool: np.ndarray,
    copy_labels: np.ndarray | None = None,
) -> pd.DataFrame:
    """The long score table of every method on ``pairs`` (their experts ``experts``), plus the
    ceilings, which read the pairs' demonstrations by definition."""
    t25, demo_pair = ds.traj25, ds.demos["pair_id"].to_numpy()
    expert_traj = t25[experts]
    frames = [
        score_method(trajs, expert_traj, pairs, method, protocol)
        for protocol, by_method in answers_by_protocol.items()
        for method, trajs in by_method.items()
    ]
    oracle = t25[oracle_pool[methods.oracle(expert_traj, t25[oracle_pool])]]
    others = [t25[np.setdiff1d(np.flatnonzero(demo_pair == p), [e])] for p, e in zip(pairs, experts)]
    same_pair = same_pair_scores(ds, pairs, copy_labels, "fair")
    for protocol in answers_by_protocol:
        frames.append(score_method(oracle, expert_traj, pairs, "oracle_retrieval", protocol))
        frames.append(score_method(others, expert_traj, pairs, "same_pair_medoid", protocol))
        frames.append(same_pair.assign(protocol=protocol))
    return pd.concat(frames, ignore_index=True)


GENERATOR_PREFIXES = ("rnn_mdn_", "flow_")  # the thesis's RNN-MDN rows, the flow's rows


def chosen_generator(val_scores: pd.DataFrame) -> str:
    """The generator row (``rnn_mdn_*`` or ``flow_*``) with the lowest mean headline metric on
    the fold's own validation pairs (fair protocol): the one a user would deploy; the first name
    on ties."""
    v = val_scores[
        (val_scores.protocol == "fair")
        & (val_scores.metric == HEADLINE_METRIC)
        & val_scores.method.str.startswith(GENERATOR_PREFIXES)
    ]
    means = v.groupby("method")["value"].mean().sort_index()
    return str(means.idxmin())


def with_chosen(scores: pd.DataFrame, method: str) -> pd.DataFrame:
    """``scores`` plus a copy of ``method``'s rows named :data:`CHOSEN`."""
    return pd.concat([scores, scores[scores.method == method].assign(method=CHOSEN)], ignore_index=True)


@dataclass
class FittedFold:
    """What a fold learned and chose, from its training and validation pairs only."""

    pair_emb: np.ndarray  # (P, M) every pair's embedding (from its point cloud and instruction)
    train_emb: np.ndarray  # (D_train, M) the training demonstrations' embeddings
    train_demos: np.ndarray
    generators: dict[str, Generator]
    bias: dict[str, float]
    choices: dict
    val_scores: pd.DataFrame  # every method on the validation pairs (fair protocol), CHOSEN included
    settings: FoldSettings  # the fold's settings with its chosen pool
    flow: FlowGenerator | None = None  # the whole-trajectory flow (s.flow set), else None


def fit_fold(
    ds: ProcessedDataset,
    dtw15: np.ndarray,
    split: FoldSplit,
    s: FoldSettings,
    log: Callable | None = None,
    stopwatch: Stopwatch | None = None,
) -> FittedFold:
    """Train the encoder and the decoders on the training pairs; on the validation pairs the DME
    snapshot, early stopping, the pool, the sampling biases, the generator to deploy and the
    validation scores of every method. ``stopwatch`` times each phase."""
    phase = (stopwatch or Stopwatch()).phase
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, val_demos = fold_demos(demo_pair, split)
    with phase("encoder"):
        encoder, encoder_choice = train_fold_encoder(ds, dtw15, split, s, log=_prefixed(log, "encoder"))
    with torch.no_grad():
        pair_emb = encoder.embed_pairs(
            torch.as_tensor(ds.pc_grid, dtype=torch.float32), torch.as_tensor(ds.bow, dtype=torch.float32)
        ).numpy()
        train_emb = encoder.embed_trajs(torch.as_tensor(ds.traj15[train_demos], dtype=torch.float32)).numpy()
    val_pairs = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    val_experts = optimal_among(dtw15, demo_pair, val_pairs, val_demos)
    with phase("pool"):
        s, pool_choice = choose_pool(ds, val_pairs, val_experts, train_demos, split.train_pairs, s)
    generators, bias, choices = {}, {}, {"dme": encoder_choice, "pool": pool_choice}
    choices["copies"] = {
        "train_demos_left_out": int(len(_demos_of(demo_pair, split.train_pairs)) - len(train_demos)),
        "val_demos_left_out": int(len(_demos_of(demo_pair, split.val_pairs)) - len(val_demos)),
    }
    val_r = retrieve(ds, dtw15, val_pairs, pair_emb, train_emb, train_demos, split.train_pairs, s)
    trained = {}
    for v in s.evaluate.models:
        with phase(f"decoder_{v}"):
            trained[v] = train_fold_decoder(
                v, ds, pair_emb, train_demos, val_demos, s, log=_prefixed(log, f"rnn_mdn_{v}")
            )
    if s.evaluate.guided:  # the full context plus a retrieved trajectory: the pool pick of the demonstration's pair
        val_pick = dict(zip(val_pairs, val_r.pool_mbr))
        guides = np.concatenate(
            [
                leave_pair_out_picks(ds, train_demos, split.train_pairs, s),
                [val_pick[p] for p in demo_pair[val_demos]],
            ]
        ).astype(int)
        with phase("decoder_guided"):
            trained["guided"] = train_fold_decoder(
                "full", ds, pair_emb, train_demos, val_demos, s, log=_prefixed(log, "rnn_mdn_guided"), guides=guides
            )
    for variant, (gen, final) in trained.items():
        with phase("biases"):
            generators[variant] = gen
            for name, (bias[name], per_bias) in choose_biases(
                variant, gen, ds, val_r, pair_emb[val_pairs], val_experts, s
            ).items():
                choices[f"rnn_mdn_{name}"] = {"bias": bias[name], "val_by_bias": per_bias}
            choices[f"rnn_mdn_{variant}"] = {
                "best_epoch": final.get("best_epoch"),
                "epochs_run": final.get("epochs_run"),
                "val_loss": final.get("test/loss"),
                **choices[f"rnn_mdn_{variant}"],
            }
    flow = None
    if s.flow is not None:
        with phase("flow"):
            flow, choices["flow"] = fit_fold_flow(ds, train_demos, split.train_pairs, val_r, val_experts, s, log)
        bias.update(choices["flow"]["noise_scale"])
    with phase("validation_answers"):
        val_answers = answers(ds, val_r, pair_emb[val_pairs], generators, bias, s, "fair", seed=s.seed, flow=flow)
        val_scores = score_fold(ds, {"fair": val_answers}, val_pairs, val_experts, train_demos, split.copy_labels)
    if generators or flow is not None:
        choices[CHOSEN] = chosen_generator(val_scores)
        val_scores = with_chosen(val_scores, choices[CHOSEN])
    return FittedFold(
        pair_emb=pair_emb,
        train_emb=train_emb,
        train_demos=train_demos,
        generators=generators,
        bias=bias,
        choices=choices,
        val_scores=val_scores,
        settings=s,
        flow=flow,
    )


def fit_fold_flow(
    ds: ProcessedDataset,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    val_r: Retrieval,
    val_experts: np.ndarray,
    s: FoldSettings,
    log: Callable | None = None,
) -> tuple[FlowGenerator, dict]:
    """The flow trained on the training demonstrations, and for each of its rows the noise scale
    of ``s.flow.noise_grid`` with the lowest mean headline metric on the validation pairs."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    gen = fit_flow(
        ds.traj25[train_demos],
        feats[demo_pair[train_demos]],
        feats[train_pairs],
        s.flow,
        seed=s.seed,
        device=s.device,
        log=_prefixed(log, "flow"),
    )
    pool_trajs = [ds.traj25[p] for p in val_r.pool]
    chosen, by_noise = {}, {}
    for j, name in enumerate(FLOW_DECODINGS):
        val = {}
        for noise in s.flow.noise_grid:
            a = flow_answers(
                gen, name, val_r.raw_feats, pool_trajs, val_r.pool_weights, s.flow, noise_scale=noise, seed=s.seed + j
            )
            scores = score_method(a, ds.traj25[val_experts], range(len(val_experts)), name, "fair")
            val[float(noise)] = float(scores.query("metric == @HEADLINE_METRIC")["value"].mean())
        chosen[name], by_noise[name] = min(val, key=val.get), val
    return gen, {"noise_scale": chosen, "val_by_noise": by_noise}


def fair_answers(
    ds: ProcessedDataset, dtw15: np.ndarray, fitted: FittedFold, split: FoldSplit, pairs: np.ndarray
) -> tuple[Retrieval, dict[str, np.ndarray]]:
    """Every method's answer for ``pairs`` under the fair protocol: from their point clouds and
    instructions and the training data only."""
    s = fitted.settings
    r = retrieve(ds, dtw15, pairs, fitted.pair_emb, fitted.train_emb, fitted.train_demos, split.train_pairs, s)
    return r, answers(
        ds, r, fitted.pair_emb[pairs], fitted.generators, fitted.bias, s, "fair", seed=s.seed + 1000, flow=fitted.flow
    )


def experts_with_copy(copy_labels: np.ndarray | None, experts: np.ndarray, demos: np.ndarray) -> int:
    """How many of ``experts`` have a copy (same copy set) among ``demos``."""
    if copy_labels is None:
        return 0
    return int(np.isin(copy_labels[np.asarray(experts, dtype=int)], copy_labels[np.asarray(demos, dtype=int)]).sum())


def run_fold(
    ds: ProcessedDataset, dtw15: np.ndarray, split: FoldSplit, s: FoldSettings, log: Callable | None = None
) -> FoldResult:
    """Train, choose on validation, answer and score the test pairs of one fold."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    stopwatch = Stopwatch()
    fitted = fit_fold(ds, dtw15, split, s, log, stopwatch)
    test_pairs = split.test_pairs[np.isin(split.test_pairs, demo_pair)]
    with stopwatch.phase("test_answers"):
        r, fair = fair_answers(ds, dtw15, fitted, split, test_pairs)
        experts = optimal_demos(dtw15, demo_pair, test_pairs)  # the test demonstrations are read from here on
        thesis = answers(
            ds,
            r,
            fitted.pair_emb[test_pairs],
            fitted.generators,
            fitted.bias,
            fitted.settings,
            "thesis",
            ds.traj25[experts],
            seed=fitted.settings.seed + 2000,
        )
        thesis.update({name: fair[name] for name in fair if name.startswith("flow_")})  # no start pose: alike
        scores = score_fold(
            ds, {"fair": fair, "thesis": thesis}, test_pairs, experts, fitted.train_demos, split.copy_labels
        )
    if CHOSEN in fitted.choices:
        scores = with_chosen(scores, fitted.choices[CHOSEN])
    scores.insert(0, "fold", split.fold)
    choices = dict(fitted.choices)
    choices["copies"] = {
        **choices["copies"],
        "test_experts_with_copy_in_training": experts_with_copy(split.copy_labels, experts, fitted.train_demos),
    }
    val_scores = fitted.val_scores.copy()
    val_scores.insert(0, "fold", split.fold)
    logger.info(f"fold {split.fold}: {stopwatch.summary()}")
    if log is not None:
        log(stopwatch.metrics(), 0)
    return FoldResult(scores=scores, choices=choices, val_scores=val_scores)


def _prefixed(log: Callable | None, prefix: str) -> Callable | None:
    if log is None:
        return None
    return lambda metrics, step: log({f"{prefix}/{k}": v for k, v in metrics.items()}, step)
