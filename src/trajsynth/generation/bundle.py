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
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import torch

from ..config.schema import GENERATORS
from ..data.processed import save_npz
from ..data.records import N_FEATURES
from ..errors import DamagedStageOutputError, TrajsynthError, why
from ..inference.flow import FlowGenerator, load_flow, save_flow
from ..inference.generator import Generator
from ..inference.retrieval import raw_features
from ..io import atomic_path, load_arrays, sealed, unsealed
from ..models.decoder import context_dim_for, load_decoder, save_decoder
from ..models.encoder import load_encoder, save_encoder

FORMAT = "trajsynth-bundle/1"
LIBRARY_KEYS = ("pair_features", "demo_pair", "demo_emb", "traj15", "traj25")
# What bundle.json must hold (``trained_on`` and the flow's entries came later, so are optional);
# any other key is refused: one a damaged byte renamed (its seal's too) would otherwise go unseen.
META_KEYS = ("format", "source", "variant", "steps", "vocabulary", "grid", "norm_mean", "norm_std")
META_KEYS += ("pool_pairs", "pool_temperature", "decoding", "max_samples")
OPTIONAL_META_KEYS = ("trained_on",)
DECODING_KEYS = ("start", "selection", "n_candidates", "bias")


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
            (tmp / "bundle.json").write_text(json.dumps(sealed(meta), indent=2) + "\n")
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
        try:  # bundles made before the seal have none: their keys are checked below
            meta = unsealed(meta)
        except ValueError as e:
            raise ModelLoadError(f"{meta_path}: damaged ({e})") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
            raise ModelLoadError(f"{meta_path}: format {found!r}, expected {FORMAT!r}")
        check_meta(meta, meta_path)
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
            library = Library(**load_arrays(folder / "library.npz", LIBRARY_KEYS))
        except DamagedStageOutputError as e:
            raise ModelLoadError(f"{folder / 'library.npz'}: does not load ({e.reason})") from None
        check_consistent(folder, meta, loaded["encoder.pt"], loaded["decoder.pt"], library)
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


def check_meta(meta: dict, path: Path) -> None:
    """:class:`ModelLoadError` naming the first key of :data:`META_KEYS` (or of its ``decoding``)
    that ``meta``, a bundle.json, lacks, or normalisation statistics that are not 7 finite numbers."""
    missing = [k for k in META_KEYS if k not in meta]
    unknown = sorted(set(meta) - {*META_KEYS, *OPTIONAL_META_KEYS})
    if unknown:
        raise ModelLoadError(f"{path}: unknown key {', '.join(unknown)}; not a bundle the package stage wrote")
    decoding = meta.get("decoding")
    if not missing and isinstance(decoding, dict):
        missing = [f"decoding.{k}" for k in DECODING_KEYS if k not in decoding]
        unknown = sorted(set(decoding) - {f.name for f in fields(DefaultDecoding)})
        if unknown:
            raise ModelLoadError(f"{path}: decoding has unknown key {', '.join(unknown)}")
    elif not missing:
        missing = ["decoding (an object)"]
    if missing:
        raise ModelLoadError(f"{path}: no key {', '.join(missing)}; not a bundle the package stage wrote")
    for key in ("norm_mean", "norm_std"):
        values = np.asarray(meta[key], dtype=float) if isinstance(meta[key], list) else np.array([])
        if values.shape != (7,) or not np.isfinite(values).all():
            raise ModelLoadError(f"{path}: {key} must be 7 finite numbers, got {meta[key]!r}")


def decoder_misfit(decoder, encoder, variant: str) -> str | None:
    """Why ``decoder`` cannot read the contexts ``encoder`` makes for ``variant`` (its embedding, then
    the start pose), or None where it can: a decoder trained on contexts of another width."""
    emb, width = encoder.config.embed_dim, decoder.config.context_dim
    if width != context_dim_for(variant, emb):
        return (
            f"context of {width} numbers, but variant {variant!r} of the encoder's "
            f"{emb}-dimensional embedding needs {context_dim_for(variant, emb)}"
        )
    return None


def check_consistent(folder: Path, meta: dict, encoder, decoder, library: Library) -> None:
    """:class:`ModelLoadError` naming the file that does not fit the others: a decoder that does not
    read the encoder's contexts (:func:`decoder_misfit`), a library not of the encoder's sizes or of
    bundle.json's trajectory length."""
    misfit = decoder_misfit(decoder, encoder, meta["variant"])
    if misfit:
        raise ModelLoadError(f"{folder / 'decoder.pt'}: {misfit}")
    emb = encoder.config.embed_dim
    n_demos, n_pairs = len(library.demo_pair), len(library.pair_features)
    expected = {
        "pair_features": (n_pairs, encoder.config.pc_dim + encoder.config.lang_dim),
        "demo_emb": (n_demos, emb),
        "traj15": (n_demos, None, N_FEATURES),  # the encoder's length: any
        "traj25": (n_demos, meta["steps"], N_FEATURES),
    }
    for key, shape in expected.items():
        got = getattr(library, key).shape
        if len(got) != len(shape) or any(e is not None and g != e for g, e in zip(got, shape, strict=True)):
            wanted = tuple("*" if e is None else e for e in shape)
            raise ModelLoadError(f"{folder / 'library.npz'}: {key} has shape {got}, expected {wanted}")
    if n_demos and (library.demo_pair.min() < 0 or library.demo_pair.max() >= n_pairs):
        raise ModelLoadError(f"{folder / 'library.npz'}: demo_pair outside 0 to {n_pairs - 1}")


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
