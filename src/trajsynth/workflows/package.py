"""The `package` stage: bundle the trained encoder and decoder with everything generation needs,
write the model card, log the bundle as an ``mlflow.pyfunc`` model and register it."""

from __future__ import annotations

import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import mlflow
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from ..config.schema import Config
from ..data.processed import ProcessedDataset
from ..errors import DamagedStageOutputError
from ..generation.bundle import DefaultDecoding, ModelBundle, build_library, decoder_misfit
from ..generation.card import model_card
from ..generation.generate import generate, retrieve
from ..generation.pyfunc import input_example, signature
from ..generation.query import Query, point_cloud_query
from ..inference.flow import FLOW_FILE, load_flow
from ..inference.generator import Generator
from ..io import describe_output, read_csv, write_json, write_text
from ..metrics import dtw_mt_matrix, optimal_demos
from ..metrics.interaction import interaction_error
from ..models.decoder import load_decoder
from ..models.encoder import load_encoder
from ..paths import ROOT
from ..plots.trajectories import plot_answers
from ..tracking.provenance import git_commit

if TYPE_CHECKING:
    from ..stage import StageRunContext

CARD_BASELINES = (
    "stand_still",
    "dme_nn",
    "nn_replay",
    "raw_feature_nn",
    "raw_pool_mbr",
    "random_replay_rmbr",
    "hover_far",
    "chance",
    "oracle_retrieval",
    "same_pair",
)


def build_bundle(c: Config, ds: ProcessedDataset, *, models: Path, data_hash: str, config_yaml: str) -> ModelBundle:
    encoder = load_encoder(models / "encoder" / "encoder.pt")
    decoder_path = models / "decoder" / f"{c.package.variant}.pt"
    decoder = load_decoder(decoder_path)
    p, e = c.package, c.evaluate
    grid = (
        None
        if ds.meta.get("source") == "dme_npy"
        else {"cells": c.preprocess.grid_cells, "voxel_sizes": list(c.preprocess.voxel_sizes)}
    )
    train = ds.split_index("train")
    library = build_library(ds, encoder)
    misfit = decoder_misfit(decoder, encoder, p.variant)
    if misfit:  # as ModelBundle.load refuses it: a decoder trained on other contexts is never registered
        shown, rerun = describe_output(decoder_path, "train_decoder")
        raise DamagedStageOutputError(f"{shown} does not fit the encoder ({misfit}): rerun {rerun}", misfit)
    return ModelBundle(
        encoder=encoder,
        generator=Generator(decoder, p.variant, ds.norm_mean, ds.norm_std, steps=ds.traj25.shape[1]),
        library=library,
        source=str(ds.meta.get("source")),
        vocabulary=list(ds.meta["vocabulary"]),
        grid=grid,
        pool_pairs=e.pool_pairs,
        pool_temperature=e.pool_temperature,
        decoding=default_decoding(c),
        max_samples=p.max_samples,
        trained_on={
            "train_pairs": int(ds.demos["pair_id"].iloc[train].nunique()),
            "train_demos": int(len(train)),
            "data_hash": data_hash,
        },
        config_yaml=config_yaml,
        flow=load_flow(models / "flow" / FLOW_FILE),
    )


def card_scores(reports: Path, row: str, variant: str) -> tuple[pd.DataFrame, str, str]:
    """The scores the card shows: the cross-validated headline (fair protocol) where the real
    pipeline wrote one, with the packaged recipe's ``row`` (:func:`headline_row`), else the
    synthesis table of train_decoder (Table 5-3 with its baselines, the RNN-MDN ``variant``'s row)."""
    headline = reports / "headline.csv"
    if headline.exists():
        h = read_csv(headline, stage="headline")
        h = h[h["protocol"] == "fair"].pivot_table(
            index="method", columns="metric", values=["mean", "ci_low", "ci_high"]
        )
        keep = [m for m in (row, *CARD_BASELINES) if m in h.index]
        scores = pd.DataFrame(
            {
                "method": keep,
                "dtw_mt": h.loc[keep, ("mean", "dtw_mt")].to_numpy(),
                "ci_low": h.loc[keep, ("ci_low", "dtw_mt")].to_numpy(),
                "ci_high": h.loc[keep, ("ci_high", "dtw_mt")].to_numpy(),
                "accuracy": h.loc[keep, ("mean", "accuracy")].to_numpy(),
                **{
                    m: h.loc[keep, ("mean", m)].to_numpy()
                    for m in ("dtw_mt_expert", "success", "interaction_translation_cm")
                    if ("mean", m) in h.columns
                },
            }
        )
        return (
            scores,
            "Cross-validated (5 grouped folds, fair protocol, test pairs; the packaged model itself"
            " was trained once on the pipeline's split with the same recipe).",
            row,
        )
    t = read_csv(reports / "tables" / "decoder" / "table_5_3.csv", stage="train_decoder")
    scores = pd.DataFrame(
        {
            "method": t["model"].map(lambda m: m if m in CARD_BASELINES else f"rnn_mdn_{m}"),
            "dtw_mt": t["dtw_mt"],
            "ci_low": t["dtw_mt_ci_low"],
            "ci_high": t["dtw_mt_ci_high"],
            "accuracy": t["accuracy"],
        }
    )
    return (
        scores,
        "The synthesis evaluation of train_decoder (thesis Table 5-3, the pipeline's test split,"
        " the thesis's decoding; the packaged generator and decoding are not scored there).",
        f"rnn_mdn_{variant}" if row.startswith("rnn_mdn_") else row,  # the flow has no row there
    )


FLOW_ROWS = {"self": "flow_mbr", "pool": "flow_rmbr"}  # the flow's selection -> its headline row


def named_decoding(c: Config):
    """The evaluate.decodings entry package.decoding names (validate checked it is there)."""
    return next(d for d in c.evaluate.decodings if d.name == c.package.decoding)


def default_decoding(c: Config) -> DefaultDecoding:
    """How the bundle answers by default: the named decoding's start, selection and candidates;
    for the flow, that selection with the candidate count evaluate.flow scores it with."""
    p, d, f = c.package, named_decoding(c), c.evaluate.flow
    n = d.n_candidates
    if p.generator == "flow" and d.selection in FLOW_ROWS:
        n = f.mbr_candidates if d.selection == "self" else f.rmbr_candidates
    return DefaultDecoding(d.start, d.selection, n, p.bias, p.generator, p.noise_scale)


def headline_row(c: Config) -> str:
    """The headline row that scores what the package answers with by default: ``flow_mbr`` /
    ``flow_rmbr`` for the flow, ``rnn_mdn_<variant>_<decoding>`` for the RNN-MDN."""
    p, d = c.package, named_decoding(c)
    if p.generator == "flow":
        return FLOW_ROWS.get(d.selection, "flow (this decoding is not scored)")
    return f"rnn_mdn_{p.variant}_{d.name}"


def example_query(ds: ProcessedDataset, bundle: ModelBundle, raw: Path) -> Query:
    """A test pair of the data as a request: its point cloud file (raw layouts) or grid row."""
    test = ds.split_index("test", of="pairs")
    j = int(test[0]) if len(test) else 0
    pair = ds.pairs.iloc[j]
    cloud = raw / str(pair["object_id"]) / f"pointcloud_{pair['object_id']}_{pair['part_id']}"
    if bundle.grid is not None and cloud.exists():
        return point_cloud_query(cloud, str(pair["instruction"]), bundle.grid, bundle.vocabulary)
    return Query(ds.pc_grid[j].astype(np.float32), ds.bow[j].astype(np.float32))


FIGURE_PAIRS = 3  # test pairs drawn in figures/deployed.png
FIGURE_ANSWERS = 3  # the deployed model's answers drawn per pair


def answers_figure(ds: ProcessedDataset, bundle: ModelBundle, path: Path, seed: int) -> Path:
    """figures/deployed.png: for test pairs of the data's split (evenly spread over them), the
    deployed model's answers (its default decoding) beside the pair's expert (its optimal
    demonstration) and the retrieved answer (the pool's MBR pick, ``raw_pool_mbr``), over the
    part's point cloud; each title gives the interaction-pose translation error of both."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    test = ds.split_index("test", of="pairs")
    test = test[np.isin(test, demo_pair)]
    chosen = test[np.unique(np.linspace(0, len(test) - 1, min(FIGURE_PAIRS, len(test))).round().astype(int))]
    panels = []
    for k, j in enumerate(chosen):
        own = np.flatnonzero(demo_pair == j)
        local = optimal_demos(dtw_mt_matrix(list(ds.traj15[own]), progress=False), np.zeros(len(own), int), [0])
        expert = ds.traj25[own[local[0]]]
        query = Query(ds.pc_grid[j].astype(np.float32), ds.bow[j].astype(np.float32))
        generated = generate(bundle, query, n_samples=FIGURE_ANSWERS, seed=seed + k).trajectories
        retrieved = bundle.library.traj25[retrieve(bundle, query).pool_mbr]
        gen_cm = interaction_error(generated, np.repeat(expert[None], len(generated), 0))[0]
        ret_cm = interaction_error(retrieved[None], expert[None])[0][0]
        title = (
            f"test pair {int(j)}\ninteraction error: generated {np.median(gen_cm):.1f} cm"
            f" (median of {len(generated)}), retrieved {ret_cm:.1f} cm"
        )
        panels.append(
            {"title": title, "pc_grid": ds.pc_grid[j], "expert": expert, "retrieved": retrieved, "generated": generated}
        )
    d = bundle.decoding
    label = f"generated ({d.generator}, selection {d.selection})"
    return plot_answers(panels, path, generated_label=label)


REGISTRY_DESCRIPTION = (
    "Robot manipulation trajectories (gripper status, position, orientation; 25 waypoints) for an object part's"
    " point cloud and a natural-language instruction, trained on Robobarista-style demonstrations. One version per"
    " pipeline run; the alias names the data source of the pipeline's main line (models:/trajsynth@real,"
    " models:/trajsynth@synthetic); each version's tags say its data source, commit, profile and DVC experiment."
)


def registry_alias(data_source: str, profile: str, dvc_experiment: str, commit: str) -> str | None:
    """The alias a new version takes: the pipeline's data source (``real`` for the export) when it
    comes from the pipeline's main line (no profile, no ``dvc exp run``, a clean commit), else None."""
    if profile != "none" or dvc_experiment or commit.endswith("-dirty") or commit.startswith("unknown"):
        return None
    return "real" if data_source == "dme_npy" else data_source


def version_description(card: str) -> str:
    """A model version's text in the registry: the card's summary and its scores table."""
    summary = [line for line in card.split("## Training data")[0].splitlines()[1:] if line.strip()]
    _, _, scores = card.partition("## How well it does")
    table = scores.split("\n## ", 1)[0].strip()
    return "\n\n".join([*summary, table]).strip()


def register_version(client, name: str, model, *, run_id: str, tags: dict, description: str) -> str:
    """A new version of ``name`` for the logged ``model`` (log_model's ModelInfo), as
    ``mlflow.register_model`` makes it, with its tags (data source, commit, profile, DVC experiment:
    one name holds both pipelines' models) and description written in the same call, one
    transaction of the store: a kill after it never leaves a READY version that does not say what
    it is. Returns the version."""
    try:
        client.create_registered_model(name)
    except mlflow.MlflowException as e:
        if e.error_code not in ("RESOURCE_ALREADY_EXISTS", "ALREADY_EXISTS"):
            raise
    created = client.create_model_version(
        name,
        model.model_uri,
        run_id=run_id,
        tags={k: str(v) for k, v in tags.items()},
        description=description,
        model_id=model.model_id,
    )
    return str(created.version)


def log_and_register(
    bundle_dir: Path,
    example: pd.DataFrame,
    *,
    uri: str,
    run_id: str,
    name: str,
    tags: dict,
    description: str = "",
    alias: str | None = None,
) -> dict:
    """Log the bundle as the run's ``model`` (pyfunc from code, with the package's code, signature,
    input example and the model card among its artifacts), register it as a new version of ``name``
    with ``tags``, ``description`` and, when given, ``alias`` moved onto it."""
    mlflow.set_tracking_uri(uri)
    mlflow.set_registry_uri(uri)
    with tempfile.TemporaryDirectory() as tmp, mlflow.start_run(run_id=run_id):
        code = Path(tmp) / "trajsynth"  # the package's source without bytecode and numba caches
        shutil.copytree(ROOT / "src" / "trajsynth", code, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        info = mlflow.pyfunc.log_model(
            name="model",
            python_model=str(code / "generation" / "mlflow_model.py"),
            artifacts={"bundle": str(bundle_dir), "model_card": str(bundle_dir / "MODEL_CARD.md")},
            code_paths=[str(code)],
            signature=signature(),
            input_example=example,
            pip_requirements=_requirements(),
        )
        mlflow.log_artifact(str(bundle_dir / "MODEL_CARD.md"))  # also on the run's page in the UI
    client = mlflow.MlflowClient(uri, uri)
    version = register_version(client, name, info, run_id=run_id, tags=tags, description=description)
    client.set_registered_model_tag(name, "project", "trajsynth")
    client.update_registered_model(name, description=REGISTRY_DESCRIPTION)
    if alias:  # the pipeline's main line only: a profile's or a `dvc exp run`'s version gets none
        client.set_registered_model_alias(name, alias, version)
    return {
        "name": name,
        "version": version,
        "model_uri": f"models:/{name}/{version}",
        "run_uri": f"runs:/{run_id}/model",
        "run_id": run_id,
        "alias": alias,
        **tags,
    }


def _requirements() -> list[str]:

    return [
        f"{p}=={metadata.version(p)}"
        for p in (
            "torch",
            "mlflow",
            "numpy",
            "scipy",
            "pandas",
            "numba",
            "scikit-learn",
            "matplotlib",
            "plotly",
            "pyyaml",
        )
    ]


def run_package(c: Config, run: StageRunContext) -> dict:
    """The stage: bundle (paths.bundle), model card (also reports/model_card.md), the MLflow model
    logged to the stage's run and registered, reports/registered_model.json; returns what was
    registered."""
    ds = ProcessedDataset.load(c.paths.processed)
    commit = git_commit(c.paths.root)
    bundle = build_bundle(
        c,
        ds,
        models=Path(c.paths.models),
        data_hash=run.data_hash,
        config_yaml=OmegaConf.to_yaml(run.raw_cfg, resolve=True),
    )
    reports = Path(c.paths.reports)
    scores, scores_from, row = card_scores(reports, headline_row(c), c.package.variant)
    card = model_card(bundle, scores, scores_from=scores_from, row=row, commit=commit, profile=c.profile_name)
    bundle.save(c.paths.bundle, card)
    write_text(reports / "model_card.md", card)
    example = input_example(bundle, example_query(ds, bundle, Path(c.paths.raw)))
    # DVC names a `dvc exp run` in DVC_EXP_NAME: its version is tagged as an experiment's, with no alias
    tags = {
        "data_source": c.data.source,
        "git_commit": commit,
        "profile": c.profile_name,
        "dvc_experiment": os.environ.get("DVC_EXP_NAME", ""),
    }
    registered = log_and_register(
        Path(c.paths.bundle),
        example,
        uri=run.uri,
        run_id=run.run_id,
        name=c.package.registered_name,
        tags=tags,
        description=version_description(card),
        alias=registry_alias(c.data.source, c.profile_name, tags["dvc_experiment"], commit),
    )
    write_json(reports / "registered_model.json", registered)
    answers_figure(ds, bundle, reports / "figures" / "deployed.png", seed=c.seed)
    run.log_artifact(reports / "figures" / "deployed.png")
    return registered
