"""The synthesis evaluation of thesis Sections 5-4-2 and 5-5-3: Tables 5-1 to 5-5.

Every generated, retrieved and expert trajectory is compared at the decoder's resolution
(25 waypoints, absolute poses). A test pair's expert is its optimal demonstration (a held-out
demonstration: the whole pair is in the test split). Generated trajectories are stochastic,
so each test pair gets ``n_samples`` of them and the tables average over pairs and samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..data.records import GRIPPER_STATES
from ..metrics import accuracy, dtw_mt, trajectory_table

ACCURACY_THRESHOLD = 10.0  # generated or retrieved trajectories (thesis 5-3)


def paired_dtw(generated: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """DTW-MT of generated[i] against reference[i], (n,)."""
    return np.array([dtw_mt(g, r) for g, r in zip(generated, reference)])


def gripper_share(trajs: np.ndarray) -> np.ndarray:
    """(n, 3) open / close / hold fraction of each (T, 10) trajectory."""
    status = np.argmax(np.asarray(trajs)[..., :3], axis=-1)
    return np.stack([(status == k).mean(axis=-1) for k in range(3)], axis=-1)


def statistics_rows(trajs: np.ndarray, source: str) -> pd.DataFrame:
    """Tables 5-1 and 5-2: per initial gripper status, mean percentages, transitions, motion."""
    table = trajectory_table(trajs)
    rows = table.groupby("initial_gripper").mean(numeric_only=True).reindex(GRIPPER_STATES).dropna(how="all")
    rows.insert(0, "n", table.groupby("initial_gripper").size().reindex(rows.index))
    rows.index = [f"{status} ({source})" for status in rows.index]
    return rows


@dataclass
class Generator:
    """A trained decoder with what sampling needs; ``variant`` says which context it reads."""

    model: object
    variant: str
    norm_mean: np.ndarray
    norm_std: np.ndarray
    steps: int = 25

    def generate(self, embedding, start_pose, first_gripper, *, n_samples: int, bias: float, seed: int) -> np.ndarray:
        """(n, n_samples, steps, 10) trajectories for n contexts, all batched in one call."""
        import torch

        from ..models.decoder import build_context
        from ..models.sampling import sample_trajectories

        n = len(start_pose)
        first_gripper = [GRIPPER_STATES.index(g) if isinstance(g, str) else int(g) for g in first_gripper]
        rep = lambda a: np.repeat(np.asarray(a), n_samples, axis=0)  # noqa: E731 - sample-major copies
        context = None
        if self.variant != "none":
            context = build_context(torch.as_tensor(rep(embedding), dtype=torch.float32),
                                    torch.as_tensor(rep(start_pose), dtype=torch.float32), self.variant,
                                    embedding_dim=np.asarray(embedding).shape[1]).numpy()
        out = sample_trajectories(self.model, n * n_samples, self.steps, context=context, start_pose=rep(start_pose),
                                  first_gripper=rep(first_gripper), norm_mean=self.norm_mean, norm_std=self.norm_std,
                                  bias=bias, seed=seed)
        return out["trajectories"].reshape(n, n_samples, self.steps, 10)

    def hallucinate(self, n: int, status: str, *, bias: float, seed: int) -> np.ndarray:
        """Section 5-4-2: from a zero offset and the identity pose, no context (n, steps, 10)."""
        pose = np.tile([0.0, 0, 0, 0, 0, 0, 1], (n, 1))
        emb = np.zeros((n, 0))
        if self.variant != "none":
            raise ValueError("hallucination needs the model without context (variant 'none')")
        return self.generate(emb, pose, [status] * n, n_samples=1, bias=bias, seed=seed)[:, 0]


def hallucination_tables(gen: Generator, train: np.ndarray, test: np.ndarray, n: int, bias: float,
                         seed: int) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """Tables 5-1 and 5-2: hallucinated trajectories per initial status beside train and test."""
    samples = {s: gen.hallucinate(n, s, bias=bias, seed=seed + k) for k, s in enumerate(GRIPPER_STATES)}
    sampled = pd.concat([statistics_rows(samples[s], "sampled") for s in GRIPPER_STATES])
    table = pd.concat([sampled, statistics_rows(train, "train"), statistics_rows(test, "test")])
    return table, samples


def first_status(trajs: np.ndarray) -> list[str]:
    return [GRIPPER_STATES[k] for k in np.argmax(np.asarray(trajs)[:, 0, :3], axis=1)]


def score(generated: np.ndarray, expert: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Mean DTW-MT and accuracy (< 10) of (n, S, T, 10) samples against (n, T, 10) experts."""
    n, S = generated.shape[:2]
    d = paired_dtw(generated.reshape(n * S, *generated.shape[2:]), np.repeat(expert, S, axis=0)).reshape(n, S)
    return float(d.mean()), float(accuracy(d, ACCURACY_THRESHOLD)), d


def share_difference(trajs: np.ndarray, expert: np.ndarray) -> np.ndarray:
    """Table 5-5: mean |share - expert share| per gripper status; trajs (n, [S,] T, 10)."""
    shares = gripper_share(trajs)
    expert_shares = gripper_share(expert)
    if shares.ndim == 3:  # (n, S, 3): several samples per pair
        expert_shares = expert_shares[:, None, :]
    return np.abs(shares - expert_shares).reshape(-1, 3).mean(axis=0)


def synthesis_tables(generators: dict[str, Generator], main: str, traj25: np.ndarray, embedding: np.ndarray,
                     expert_ids: np.ndarray, nn_ids: np.ndarray, chance_ids: np.ndarray, *, n_samples: int,
                     bias: float, seed: int) -> dict:
    """Tables 5-3, 5-4 and 5-5 on the test pairs.

    ``embedding`` (n, M) of the n test pairs; ``expert_ids`` / ``nn_ids`` (n,) demonstration
    indices into ``traj25``; ``chance_ids`` (n, draws) random training demonstrations.
    ``generators`` holds a decoder per context variant; ``main`` names "our RNN model".
    """
    expert, nn = traj25[expert_ids], traj25[nn_ids]
    start_expert, start_nn = expert[:, 0, 3:10], nn[:, 0, 3:10]
    rows_53, generated = [], {}
    for k, (variant, gen) in enumerate(generators.items()):
        g = gen.generate(embedding, start_expert, first_status(expert), n_samples=n_samples, bias=bias, seed=seed + k)
        mean, acc, _ = score(g, expert)
        rows_53.append({"model": variant, "dtw_mt": mean, "accuracy": acc})
        generated[variant] = g
    table_53 = pd.DataFrame(rows_53)

    nn_d = paired_dtw(nn, expert)
    rows_54 = [{"model": "nearest_neighbour", "dtw_mt": float(nn_d.mean()), "accuracy": accuracy(nn_d, ACCURACY_THRESHOLD)}]
    from_nn = {}
    for k, variant in enumerate(dict.fromkeys(["none", main])):
        if variant not in generators:
            continue
        g = generators[variant].generate(embedding, start_nn, first_status(nn), n_samples=n_samples, bias=bias,
                                         seed=seed + 100 + k)
        mean, acc, _ = score(g, expert)
        rows_54.append({"model": f"rnn_{variant}", "dtw_mt": mean, "accuracy": acc})
        from_nn[variant] = g
    table_54 = pd.DataFrame(rows_54)

    chance = traj25[chance_ids]  # (n, draws, T, 10)
    rows_55 = [("chance", share_difference(chance, expert)), ("nearest_neighbour", share_difference(nn, expert))]
    rows_55 += [(f"rnn_{v}", share_difference(g, expert)) for v, g in from_nn.items()]
    table_55 = pd.DataFrame([{"model": m, "open": d[0], "close": d[1], "hold": d[2]} for m, d in rows_55])
    return {"table_5_3": table_53, "table_5_4": table_54, "table_5_5": table_55,
            "generated": generated, "from_nn": from_nn, "expert": expert, "nn": nn}
