"""Writing generated trajectories: the raw Robobarista demonstration format (read back by the
project's own ``raw_reader.parse_demonstration``), JSON, and the figures, all into one folder
that appears complete or not at all."""

from __future__ import annotations

import json
from pathlib import Path

from ..data.raw_writer import demonstration_text
from ..io import atomic_path
from .generate import Generated
from .pyfunc import answer_records
from .query import Query


def write_outputs(folder: str | Path, g: Generated, query: Query, *, model: str, figures: bool = True) -> dict:
    """``trajectory_<i>`` (raw format), ``trajectories.json``, ``trajectories.png`` (3-D figure)
    and ``trajectories.html`` (interactive view) under ``folder``; returns the paths."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(folder) as tmp:
        tmp.mkdir()
        for i, t in enumerate(g.trajectories):
            (tmp / f"trajectory_{i}").write_text(demonstration_text(t, f"trajectory {i}"))
        doc = {
            "model": model,
            "instruction": query.instruction,
            "seed": g.seed,
            "generator": g.generator,
            **({"noise_scale": g.noise_scale} if g.generator == "flow" else {"bias": g.bias}),
            "decoding": {
                **({} if g.generator == "flow" else {"start": g.decoding.start}),
                "selection": g.decoding.selection,
                "n_candidates": g.decoding.n_candidates,
            },
            "frame": "the object part's frame (metres; quaternions x y z w)",
            "trajectories": answer_records(g),
        }
        (tmp / "trajectories.json").write_text(json.dumps(doc, indent=2) + "\n")
        if figures:
            # lazy: matplotlib and plotly load only when figures are asked for
            from .views import interactive_view, trajectory_figure

            title = query.instruction or "export query"
            trajectory_figure(g.trajectories, query, title).savefig(tmp / "trajectories.png", dpi=120)
            (tmp / "trajectories.html").write_text(interactive_view(g.trajectories, g.log_likelihood, query, title))
    names = ["trajectories.json"] + [f"trajectory_{i}" for i in range(len(g.trajectories))]
    if figures:
        names += ["trajectories.png", "trajectories.html"]
    return {n: folder / n for n in names}
