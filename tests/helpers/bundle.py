"""A small model bundle in a second: tiny synthetic data, untrained (seeded) encoder, decoder and flow.

Untrained weights are enough for what these tests check (shapes, determinism, round trips,
refusals); the trained tiny pipeline's model is tested in tests/test_generation.py.
"""

from __future__ import annotations

from pathlib import Path

import torch

from tests.helpers.params import decoder_config, encoder_config, flow_section, preprocess_settings, synthetic_args
from trajsynth.data.preprocess import preprocess_raw
from trajsynth.data.raw_writer import write_raw_dataset
from trajsynth.data.synthetic import generate_synthetic
from trajsynth.generation.bundle import DefaultDecoding, ModelBundle, build_library
from trajsynth.inference.generator import Generator
from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for
from trajsynth.models.encoder import DMEEncoder
from trajsynth.workflows.flow import train_split_flow

# a flow of 2 training steps: generation's plumbing, not its quality, is what these tests check
TINY_FLOW = flow_section(iterations=2, batch_size=8, hidden=16, blocks=1, feature_dim=4, sample_steps=2)

GRID = {"cells": 10, "voxel_sizes": [0.01, 0.025]}


def tiny_raw(folder: Path):
    raw = generate_synthetic(
        **synthetic_args(n_objects=6, n_parts=8, n_instructions=8, n_demos=32, n_users=4, points_per_part=80, seed=0)
    )
    write_raw_dataset(raw, folder)
    return raw


def tiny_bundle(raw_folder: Path, variant: str = "full") -> tuple[ModelBundle, object]:
    """(bundle, processed dataset) with the raw files written under ``raw_folder``."""
    raw = tiny_raw(raw_folder)
    ds = preprocess_raw(raw, preprocess_settings(test_fraction=0.3), "synthetic")
    return _untrained(ds, GRID, variant), ds


def export_bundle(export_dir: Path) -> tuple[ModelBundle, object]:
    """(bundle, processed dataset) of the DME export (grid rows and bags-of-words, no vocabulary)."""
    from trajsynth.data.dme_npy import load_dme_npy
    from trajsynth.data.preprocess import preprocess_dme

    ds = preprocess_dme(load_dme_npy(export_dir), preprocess_settings())
    return _untrained(ds, grid=None), ds


def _untrained(ds, grid, variant: str = "full") -> ModelBundle:
    torch.manual_seed(0)
    enc = DMEEncoder(
        encoder_config(
            pc_dim=ds.pc_grid.shape[1],
            lang_dim=ds.bow.shape[1],
            h_pc=16,
            h_lang=16,
            h_pair=16,
            h_traj1=16,
            h_traj2=16,
            embed_dim=8,
        )
    ).eval()
    dec = TrajectoryDecoder(decoder_config(context_dim=context_dim_for(variant, 8), hidden_size=16)).eval()
    flow = train_split_flow(ds, TINY_FLOW, seed=0, device="cpu")
    return ModelBundle(
        enc,
        Generator(dec, variant, ds.norm_mean, ds.norm_std),
        build_library(ds, enc),
        str(ds.meta.get("source")),
        list(ds.meta["vocabulary"]),
        grid,
        pool_pairs=2,
        pool_temperature=0.035,
        decoding=DefaultDecoding("pool", "pool", 6, 0.0, "rnn_mdn", 1.0),
        max_samples=20,
        flow=flow,
    )


def cloud_file(raw_folder: Path, ds) -> tuple[Path, str]:
    """A test pair's point-cloud file and instruction."""
    j = int(ds.split_index("test", of="pairs")[0])
    p = ds.pairs.iloc[j]
    return raw_folder / p.object_id / f"pointcloud_{p.object_id}_{p.part_id}", str(p.instruction)
