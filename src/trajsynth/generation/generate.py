"""Trajectories for one query: retrieve the fair start and the pool from the training library,
sample with the bundle's generator, select, and score each answer under the model.

``generator: flow`` (the deployed default) samples whole trajectories from the flow conditioned
on the query's raw features, as the evaluation's ``flow_*`` rows do: ``selection: self`` is
``flow_mbr`` and ``pool`` is ``flow_rmbr`` (each answer the MBR pick among ``n_candidates``
samples), ``none`` returns the samples; ``start`` does not apply and the flow gives no
likelihood (``log_likelihood`` is NaN). ``generator: rnn_mdn`` is the thesis decoder:

this is the fair protocol of the evaluation (``evaluation.fold_answers.answers``) for a single new
pair: the start waypoint is the DME nearest neighbour's first one (``start: nn``) or the
retrieved pool's weighted medoid's (``start: pool``); ``selection`` and ``n_candidates`` are
those of :class:`~trajsynth.inference.decoding.Decoding`. Each of the ``n_samples`` answers
is drawn independently (one batched call), so with ``selection: pool`` every answer is the MBR
pick among its own ``n_candidates`` samples.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from ..config.schema import GENERATORS
from ..data.preprocess import normalised_offsets
from ..data.records import GRIPPER, GRIPPER_STATES, POSE
from ..errors import TrajsynthError
from ..inference import retrieval
from ..inference.decoding import Decoding, decode
from ..inference.selection import mbr_index
from ..models.decoder import ROT, TRANS, build_context, split_teacher_forcing
from ..models.mdn import mixture_nll
from .bundle import ModelBundle
from .query import InputError, Query

# What one request may cost, shared by the CLI and the served model and checked before any of it
# is done. Module constants, not params: they bound the work of one request on the serving
# machine (under the scoring server's request timeout), not anything the model learned. The
# generator's draws (and the pool selection's DTW-MT, a fixed pool per draw) grow as rows x
# n_samples x n_candidates; self selection's as rows x n_samples x n_candidates**2.
MAX_DRAWS = 5_000  # the RNN-MDN's sampling, one step at a time, is the slower generator's
MAX_SELF_RISKS = 500_000  # DTW-MT distances of self selection: one answer of 707 candidates


class RequestTimeoutError(TrajsynthError):
    """A request that ran past its time: its work was stopped between two units of it."""


@dataclass
class Deadline:
    """When a request's work must stop: :meth:`check`, called between units of work (retrieval,
    the draws, each answer's selection), raises :class:`RequestTimeoutError` once ``seconds``
    have passed on ``clock`` since ``start`` (default: when it is made). A thread cannot be
    stopped from outside, so this is what ends the work of a request whose client has gone."""

    seconds: float = math.inf
    clock: Callable[[], float] = time.monotonic
    start: float | None = None

    def __post_init__(self) -> None:
        if self.start is None:
            self.start = self.clock()

    def check(self, where: str) -> None:
        if self.clock() - self.start > self.seconds:
            raise RequestTimeoutError(
                f"the request ran past its time limit of {self.seconds:g} s (stopped {where});"
                " ask for fewer rows, n_samples or n_candidates"
            )


@dataclass
class Generated:
    trajectories: np.ndarray  # (n, T, 10) absolute waypoints [open, close, hold, t(3), q(4)]
    log_likelihood: np.ndarray  # (n,) mean log-density per predicted step under the decoder; NaN: the flow's
    start_demo: int  # library row whose first waypoint started every answer; -1: the flow's own start
    pool: np.ndarray  # library rows of the retrieved pool
    pool_weights: np.ndarray
    decoding: Decoding
    bias: float  # the RNN-MDN's sampling bias (unused by the flow)
    seed: int
    generator: str  # which one answered: flow | rnn_mdn
    noise_scale: float | None = None  # the flow's starting-noise scale (None: the RNN-MDN answered)


@dataclass
class Retrieved:
    embedding: np.ndarray  # (1, M)
    nn: int  # library row of the DME nearest neighbour
    pool: np.ndarray
    pool_weights: np.ndarray
    pool_mbr: int


@torch.no_grad()
def retrieve(bundle: ModelBundle, query: Query) -> Retrieved:
    """The query's DME embedding, its nearest training demonstration and its retrieved pool."""
    enc, lib = bundle.encoder, bundle.library
    device = next(enc.parameters()).device
    emb = (
        enc.embed_pairs(
            torch.as_tensor(query.pc_grid[None], device=device), torch.as_tensor(query.bow[None], device=device)
        )
        .cpu()
        .numpy()
    )  # (1, M)
    nn = int(retrieval.neighbours(emb, lib.demo_emb, 1)[0, 0])
    feats = retrieval.raw_features(query.pc_grid[None], query.bow[None])
    rows, pair_w = retrieval.raw_feature_neighbours(
        feats, lib.pair_features, bundle.pool_pairs, bundle.pool_temperature
    )
    members = np.flatnonzero(np.isin(lib.demo_pair, rows[0]))
    weight = np.array([pair_w[0][list(rows[0]).index(p)] for p in lib.demo_pair[members]])  # each demo its pair's
    weight = weight / weight.sum()
    local = retrieval.pool_mbr_pick(lib.traj15[members], weight)  # as the evaluation's raw_pool_mbr
    return Retrieved(emb, nn, members, weight, int(members[local]))


def max_answers(decoding: Decoding, max_samples: int) -> int:
    """The most trajectories one request may ask for with ``decoding``: ``max_samples``, or fewer
    where :func:`check_work`'s limits on the work bind first."""
    per_answer = 1 if decoding.selection == "none" else decoding.n_candidates
    most = min(max_samples, MAX_DRAWS // per_answer)
    if decoding.selection == "self":
        most = min(most, MAX_SELF_RISKS // per_answer**2)
    return most


def check_work(n_samples: int, decoding: Decoding, rows: int = 1) -> None:
    """Refuse a request whose work is over :data:`MAX_DRAWS` or :data:`MAX_SELF_RISKS`, naming
    the params and the limit, before any of the work is done."""
    per_answer = 1 if decoding.selection == "none" else decoding.n_candidates
    shape = f"{rows} rows x " if rows > 1 else ""
    draws = rows * n_samples * per_answer
    if draws > MAX_DRAWS:
        raise InputError(
            f"n_samples x n_candidates: {shape}{n_samples} x {per_answer} = {draws} samples to draw,"
            f" over the limit of {MAX_DRAWS} per request"
        )
    risks = rows * n_samples * per_answer**2
    if decoding.selection == "self" and risks > MAX_SELF_RISKS:
        raise InputError(
            f"n_samples x n_candidates^2: selection self compares {shape}{n_samples} x {per_answer}^2 = {risks}"
            f" pairs of samples, over the limit of {MAX_SELF_RISKS} per request"
        )


def resolve_options(
    bundle: ModelBundle, decoding: Decoding | None, bias: float | None, generator: str | None, noise_scale: float | None
) -> tuple[Decoding, float, str, float]:
    """A request's options with each ``None`` the bundle's: (decoding, bias, generator, noise_scale)."""
    d = bundle.decoding
    return (
        decoding or request_decoding(bundle, name="bundle"),
        d.bias if bias is None else float(bias),
        generator or d.generator,
        d.noise_scale if noise_scale is None else float(noise_scale),
    )


def check_request(
    bundle: ModelBundle,
    n_samples: int,
    decoding: Decoding,
    bias: float,
    generator: str,
    noise_scale: float,
    rows: int = 1,
) -> None:
    """Refuse a request (``rows`` queries with these resolved options) the model must not answer."""
    if generator not in GENERATORS:
        raise InputError(f"generator: {generator!r} is not one of {GENERATORS}")
    if generator == "flow" and bundle.flow is None:
        raise InputError("generator: flow, but this model has no flow (a bundle made before it): use rnn_mdn")
    if not noise_scale > 0:
        raise InputError(f"noise_scale: must be > 0, got {noise_scale!r}")
    if not 1 <= n_samples <= bundle.max_samples:
        raise InputError(f"n_samples: {n_samples} is outside 1..{bundle.max_samples} (the model's max_samples)")
    if not 1 <= decoding.n_candidates <= 10 * bundle.max_samples:
        raise InputError(f"n_candidates: {decoding.n_candidates} is outside 1..{10 * bundle.max_samples}")
    if not bias >= 0:
        raise InputError(f"bias: must be >= 0, got {bias!r}")
    check_work(n_samples, decoding, rows)


def request_decoding(
    bundle: ModelBundle,
    *,
    start: str | None = None,
    selection: str | None = None,
    n_candidates: int | None = None,
    name: str = "request",
) -> Decoding:
    """The decoding a request asks for: each option it leaves ``None`` is the bundle's. The one
    place a request meets the bundle's defaults (the CLI, the served model and :func:`generate`)."""
    d = bundle.decoding
    pick = lambda given, default: default if given is None else given  # noqa: E731
    try:
        return Decoding(name, pick(start, d.start), pick(selection, d.selection), pick(n_candidates, d.n_candidates))
    except ValueError as e:
        raise InputError(str(e).replace(f"decoding {name!r}: ", "")) from None


def generate(
    bundle: ModelBundle,
    query: Query,
    *,
    n_samples: int,
    decoding: Decoding | None = None,
    bias: float | None = None,
    seed: int = 0,
    generator: str | None = None,
    noise_scale: float | None = None,
    deadline: Deadline | None = None,
) -> Generated:
    """``n_samples`` answers to ``query`` (see the module docstring); the same seed gives the same
    trajectories. ``None`` takes the bundle's default. ``deadline`` is checked between units of
    work (none: no limit)."""
    decoding, bias, generator, noise_scale = resolve_options(bundle, decoding, bias, generator, noise_scale)
    check_request(bundle, n_samples, decoding, bias, generator, noise_scale)
    deadline = deadline or Deadline()
    deadline.check("before retrieval")
    r = retrieve(bundle, query)
    lib = bundle.library
    deadline.check("before sampling")
    if generator == "flow":
        trajs = flow_decode(bundle, query, r, n_samples, decoding, noise_scale, seed, deadline)
        nan = np.full(len(trajs), np.nan)
        return Generated(trajs, nan, -1, r.pool, r.pool_weights, decoding, bias, seed, "flow", noise_scale)
    start_demo = r.nn if decoding.start == "nn" else r.pool_mbr
    start = lib.traj25[start_demo, 0]
    pool_trajs = lib.traj25[r.pool]
    if decoding.selection == "none":
        one = Decoding(decoding.name, decoding.start, "none", n_samples)
        trajs = decode(
            bundle.generator, one, r.embedding, start[None], [pool_trajs], [r.pool_weights], bias=bias, seed=seed
        )[0]  # (n, T, 10)
    else:
        n = n_samples  # n copies of the query, one answer each, all sampled in one batch
        samples = decode(
            bundle.generator,
            Decoding(decoding.name, decoding.start, "none", decoding.n_candidates),
            np.repeat(r.embedding, n, 0),
            np.repeat(start[None], n, 0),
            [pool_trajs] * n,
            [r.pool_weights] * n,
            bias=bias,
            seed=seed,
        )  # (n, C, T, 10): decode's own draws; the selection below is decode's, with the deadline's checks
        trajs = select_each(samples, decoding.selection, pool_trajs, r.pool_weights, deadline)
    deadline.check("before scoring the answers")
    ll = log_likelihood(bundle, trajs, r.embedding)
    return Generated(trajs, ll, start_demo, r.pool, r.pool_weights, decoding, bias, seed, "rnn_mdn")


def select_each(
    samples: np.ndarray, selection: str, pool: np.ndarray, pool_weights: np.ndarray, deadline: Deadline
) -> np.ndarray:
    """(n, C, T, 10) candidates -> (n, T, 10): each answer the MBR pick among its own candidates,
    against them (``self``) or the pool (``pool``), as ``mbr_select`` picks; the deadline is
    checked before each answer (selection is the part of the work that grows fastest)."""
    picks = []
    for i, candidates in enumerate(samples):
        deadline.check(f"at the selection of answer {i + 1} of {len(samples)}")
        refs, weights = (None, None) if selection == "self" else (pool, pool_weights)
        picks.append(candidates[mbr_index(candidates, refs, weights)])
    return np.stack(picks)


def flow_decode(
    bundle: ModelBundle,
    query: Query,
    r: Retrieved,
    n: int,
    decoding: Decoding,
    noise_scale: float,
    seed: int,
    deadline: Deadline | None = None,
) -> np.ndarray:
    """(n, T, 10) answers of the flow: its samples (``selection: none``), or for each answer the
    MBR pick among its own ``n_candidates`` samples, against them (``self``, ``flow_mbr``) or
    against the retrieved pool (``pool``, ``flow_rmbr``), all sampled in one batch."""
    feats = retrieval.raw_features(query.pc_grid[None], query.bow[None])  # (1, F)
    if decoding.selection == "none":
        return bundle.flow.generate(feats, n_samples=n, noise_scale=noise_scale, seed=seed)[0]
    samples = bundle.flow.generate(
        np.repeat(feats, n, 0), n_samples=decoding.n_candidates, noise_scale=noise_scale, seed=seed
    )  # (n, C, T, 10)
    pool = bundle.library.traj25[r.pool]
    return select_each(samples, decoding.selection, pool, r.pool_weights, deadline or Deadline())


@torch.no_grad()
def log_likelihood(bundle: ModelBundle, trajs: np.ndarray, embedding: np.ndarray) -> np.ndarray:
    """(n,) mean log-density per predicted step of each trajectory under the decoder, given its
    own start pose (teacher forcing: translation + rotation mixtures + gripper softmax)."""
    gen = bundle.generator
    model = gen.model
    device = next(model.parameters()).device
    seq = torch.as_tensor(normalised_offsets(trajs, gen.norm_mean, gen.norm_std), device=device)  # (n, T, 10)
    ctx = None
    if gen.variant != "none":
        ctx = build_context(
            np.repeat(embedding, len(trajs), 0), trajs[:, 0, POSE], gen.variant, embedding_dim=embedding.shape[1]
        ).to(device)
    x, y = split_teacher_forcing(seq)
    params = model.parse(model(x, ctx)[0])
    nll = (
        mixture_nll(params.trans, y[..., TRANS])
        + mixture_nll(params.rot, y[..., ROT])
        + torch.nn.functional.cross_entropy(
            params.gripper_logits.transpose(1, 2), y[..., GRIPPER].argmax(-1), reduction="none"
        )
    )  # (n, T-1)
    return (-nll.mean(dim=1)).cpu().double().numpy()


def gripper_names(trajs: np.ndarray) -> list[list[str]]:

    return [[GRIPPER_STATES[i] for i in np.argmax(t[:, GRIPPER], axis=1)] for t in trajs]
