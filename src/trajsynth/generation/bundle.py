"""Everything generation needs, in one folder: the ``package`` stage writes it, ``generate`` and
the MLflow model read it.

```
bundle.json     format, data source, vocabulary, grid settings, normalisation statistics,
                decoder variant, default generator and decoding, retrieval settings, what it was trained on
encoder.pt      the DME (config + weights; torch.load(weights_only=True))
decoder.pt      the RNN-MDN (config + weights)
flow.pt         the whole-trajectory flow (trajsynth.inference.flow; absent in bundles made before it)
library.npz     the training demonstrations the fair start and the retrieved pool come from:
                pair_features (P, V + G) raw features of the training pairs with demonstrations,
                demo_pair (D,) row of pair_features, demo_emb (D, M) DME embeddings,
                traj15 (D, 15, 10) and traj25 (D, 25, 10) absolute trajectories
config.yaml     the resolved config of the stage that packaged it
MODEL_CARD.md   what it was trained on, how well it does, what it is for and not for
```
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..config.schema import GENERATORS
from ..data.processed import save_npz
from ..errors import DamagedStageOutputError, TrajsynthError, why
from ..inference.flow import FlowGenerator, load_flow, save_flow
from ..inference.generator import Generator
from ..inference.retrieval import raw_features
from ..io import atomic_path
from ..models.decoder import load_decoder, save_decoder
from ..models.encoder import load_encoder, save_encoder

FORMAT = "trajsynth-bundle/1"
LIBRARY_KEYS = ("pair_features", "demo_pair", "demo_emb", "traj15", "traj25")


class ModelLoadError(TrajsynthError):
    """A model folder, file or URI that does not load."""


@dataclass
class Library:
    """The training demonstrations retrieval reads (see the module docstring for shapes)."""

    pair_features: np.ndarray
    demo_pair: np.ndarray
    demo_emb: np.ndarray
    traj15: np.ndarray
    traj25: np.ndarray


@dataclass
class DefaultDecoding:
    # How the bundle answers unless a request says otherwise (trajsynth.inference.decoding): the
    # package section's decoding (trajsynth.workflows.package.default_decoding).
    start: str  # rnn_mdn only: the flow generates its own start
    selection: str
    n_candidates: int
    bias: float  # rnn_mdn's sampling bias
    generator: str
    noise_scale: float  # the flow's sampling bias: its starting noise's scale


@dataclass
class ModelBundle:
    encoder: object  # DMEEncoder, on the CPU, in eval mode
    generator: Generator  # the decoder with its variant and normalisation statistics
    library: Library
    source: str  # the data source it was trained on: synthetic | robobarista | dme_npy
    vocabulary: list[str]  # [] for the export, whose words were not exported
    grid: dict | None  # {"cells", "voxel_sizes"} of occupancy grids; None: the export's own grid format
    pool_pairs: int  # evaluate.pool_pairs: the retrieved pool's size ...
    pool_temperature: float  # ... and temperature, as the evaluation retrieves
    decoding: DefaultDecoding
    max_samples: int  # the most trajectories one request may ask for
    trained_on: dict = field(default_factory=dict)
    config_yaml: str = ""
    flow: FlowGenerator | None = None  # the whole-trajectory flow; None in bundles made before it

    @property
    def pc_dim(self) -> int:
        return self.encoder.config.pc_dim

    @property
    def bow_dim(self) -> int:
        return self.encoder.config.lang_dim

    def to_device(self, device) -> ModelBundle:
        self.encoder.to(device)
        self.generator.model.to(device)
        if self.flow is not None:
            self.flow.model.to(device)
        return self

    def save(self, folder: str | Path, card: str = "") -> None:
        g = self.generator
        meta = {
            "format": FORMAT,
            "source": self.source,
            "variant": g.variant,
            "steps": g.steps,
            "vocabulary": list(self.vocabulary),
            "grid": self.grid,
            "norm_mean": list(map(float, g.norm_mean)),
            "norm_std": list(map(float, g.norm_std)),
            "pool_pairs": self.pool_pairs,
            "pool_temperature": self.pool_temperature,
            "decoding": vars(self.decoding),
            "max_samples": self.max_samples,
            "trained_on": self.trained_on,
        }
        with atomic_path(folder) as tmp:
            tmp.mkdir()
            (tmp / "bundle.json").write_text(json.dumps(meta, indent=2) + "\n")
            save_encoder(self.encoder, tmp / "encoder.pt")
            save_decoder(g.model, tmp / "decoder.pt")
            if self.flow is not None:
                save_flow(self.flow, tmp / "flow.pt")
            save_npz(tmp / "library.npz", {k: getattr(self.library, k) for k in LIBRARY_KEYS})
            (tmp / "config.yaml").write_text(self.config_yaml)
            if card:
                (tmp / "MODEL_CARD.md").write_text(card)

    @classmethod
    def load(cls, folder: str | Path) -> ModelBundle:
        """Read a bundle folder; anything missing or unreadable is a :class:`ModelLoadError`
        naming the file."""
        folder = Path(folder)
        meta_path = folder / "bundle.json"
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, ValueError) as e:
            raise ModelLoadError(f"{meta_path}: not a trajsynth model bundle ({why(e)})") from None
        if meta.get("format") != FORMAT:
            raise ModelLoadError(f"{meta_path}: format {meta.get('format')!r}, expected {FORMAT!r}")
        loaded = {}
        files = [("encoder.pt", load_encoder), ("decoder.pt", load_decoder)]
        if (folder / "flow.pt").exists() or meta["decoding"].get("generator") == "flow":
            files.append(("flow.pt", load_flow))  # a flow bundle without its flow.pt fails here, naming it
        for name, loader in files:
            try:
                loaded[name] = loader(folder / name)
            except DamagedStageOutputError as e:  # the loader's rerun hint is for the pipeline, not here
                raise ModelLoadError(f"{folder / name}: does not load ({e.reason})") from None
            except Exception as e:  # a foreign file: torch raises many kinds
                raise ModelLoadError(f"{folder / name}: does not load ({why(e)})") from None
        try:
            with np.load(folder / "library.npz", allow_pickle=False) as z:
                library = Library(**{k: z[k] for k in LIBRARY_KEYS})
        except Exception as e:
            raise ModelLoadError(f"{folder / 'library.npz'}: does not load ({why(e)})") from None
        generator = Generator(
            loaded["decoder.pt"],
            meta["variant"],
            np.asarray(meta["norm_mean"]),
            np.asarray(meta["norm_std"]),
            steps=meta["steps"],
        )
        # a bundle made before the flow has neither: its RNN-MDN answered, with no noise to scale
        decoding = DefaultDecoding(**{"generator": "rnn_mdn", "noise_scale": 1.0, **meta["decoding"]})
        if decoding.generator not in GENERATORS:
            raise ModelLoadError(
                f"{meta_path}: decoding.generator {decoding.generator!r}, expected one of {GENERATORS}"
            )
        config = folder / "config.yaml"
        return cls(
            encoder=loaded["encoder.pt"].eval(),
            generator=generator,
            library=library,
            flow=loaded.get("flow.pt"),
            source=meta["source"],
            vocabulary=meta["vocabulary"],
            grid=meta["grid"],
            pool_pairs=meta["pool_pairs"],
            pool_temperature=meta["pool_temperature"],
            decoding=decoding,
            max_samples=meta["max_samples"],
            trained_on=meta.get("trained_on", {}),
            config_yaml=config.read_text() if config.exists() else "",
        )


def build_library(ds, encoder) -> Library:
    """The training split of a processed dataset as retrieval reads it (see the module docstring)."""
    train = ds.split_index("train")
    demo_pair_ids = ds.demos["pair_id"].to_numpy()[train]
    pairs = np.unique(demo_pair_ids)  # training pairs that have demonstrations
    with torch.no_grad():
        demo_emb = encoder.eval().embed_trajs(torch.as_tensor(ds.traj15[train], dtype=torch.float32)).numpy()
    return Library(
        pair_features=raw_features(ds.pc_grid[pairs], ds.bow[pairs]),
        demo_pair=np.searchsorted(pairs, demo_pair_ids),
        demo_emb=demo_emb,
        traj15=ds.traj15[train],
        traj25=ds.traj25[train],
    )
