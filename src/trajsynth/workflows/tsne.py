"""Stage tsne: a t-SNE map of the pair embeddings (thesis Figure 5-16), its coordinates and a
few instructions per cluster of the map."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from sklearn.cluster import KMeans
from sklearn.manifold import TSNE

from ..config.schema import Config
from ..data.contexts import Contexts
from ..data.processed import ProcessedDataset
from ..data.records import GRIPPER, GRIPPER_STATES
from ..io import atomic_path, write_json, write_text
from ..plots.embedding import plot_tsne

if TYPE_CHECKING:
    from ..stage import StageRunContext


def dominant_gripper(ds: ProcessedDataset) -> np.ndarray:
    """Per pair, the gripper status its demonstrations hold most ("" for none): the colour of
    the real export's t-SNE, whose words are unknown (hold separates the hold-below family)."""
    status = np.argmax(ds.traj25[..., GRIPPER], axis=-1)  # (D, T)
    counts = np.zeros((len(ds.pairs), 3))
    np.add.at(counts, ds.demos["pair_id"].to_numpy(), np.stack([(status == k).sum(1) for k in range(3)], axis=1))
    names = np.array(GRIPPER_STATES)
    return np.where(counts.sum(1) > 0, names[counts.argmax(1)], "")


def tsne_map(ctx: Contexts, ds: ProcessedDataset, seed: int, n_examples: int = 5) -> tuple[pd.DataFrame, dict]:
    """scikit-learn t-SNE of the pair embeddings (perplexity 5, learning rate 10, Section 5-5-1)
    and, per k-means cluster of the map, a few instructions where the words are known."""
    emb = ctx.pair_embedding.astype(np.float64)
    perplexity = float(min(5.0, max(1.0, len(emb) - 1.0)))  # t-SNE needs perplexity < n
    xy = TSNE(n_components=2, perplexity=perplexity, learning_rate=10.0, init="pca", random_state=seed).fit_transform(
        emb
    )
    families = ctx.pairs["family"].to_numpy()
    colour_by = "family" if (families != "").any() else "dominant_gripper"
    labels = families if colour_by == "family" else dominant_gripper(ds)
    k = int(min(max(2, len(set(labels) - {""})), len(emb)))
    clusters = KMeans(n_clusters=k, n_init=10, random_state=seed).fit_predict(xy)
    table = pd.DataFrame(
        {
            "pair_id": ctx.pairs["pair_id"],
            "x": xy[:, 0],
            "y": xy[:, 1],
            "label": labels,
            "cluster": clusters,
            "split": ctx.pairs["split"],
            "instruction": ctx.pairs["instruction"],
        }
    )
    listing = {
        int(cl): [s for s in table.loc[table.cluster == cl, "instruction"] if s][:n_examples]
        for cl in sorted(set(clusters))
    }
    return table, {"colour_by": colour_by, "clusters": listing, "perplexity": perplexity}


def run_tsne(c: Config, run: StageRunContext) -> dict:
    """The map as figure, CSV and plot data, the cluster listing as markdown, each recorded in
    the stage's run. Returns the number of pairs mapped and the figure's path."""
    out = Path(c.paths.figures) / "tsne"
    table, info = tsne_map(Contexts.load(c.paths.contexts), ProcessedDataset.load(c.paths.processed), c.seed)
    with atomic_path(out / "tsne.csv") as tmp:
        table.to_csv(tmp, index=False)
    write_json(Path(c.paths.reports) / "plots" / "tsne.json", table[["x", "y", "label"]].to_dict(orient="records"))
    lines = [f"# t-SNE clusters (coloured by {info['colour_by']}; perplexity {info['perplexity']})", ""]
    for cluster, examples in info["clusters"].items():
        shown = [f"- {e}" for e in examples] or ["- (words unknown)"]
        lines += [f"## cluster {cluster}", *shown, ""]
    write_text(out / "clusters.md", "\n".join(lines))
    figure = plot_tsne(table, info["colour_by"], out / "tsne.png")
    for path in (figure, out / "tsne.csv", out / "clusters.md"):
        run.log_artifact(path, "tsne")
    return {"n_pairs": len(table), "figure": figure}
