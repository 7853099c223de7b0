"""The one structured config shared by every stage.

Hydra composes ``conf/<stage>.yaml`` (groups from ``conf/``, then the tracked values of
``params.yaml``) over :class:`Config`, so a wrong type or an unknown key fails at compose
time. :func:`validate` adds range and choice checks, failing before any work starts with
one line naming the key and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from difflib import get_close_matches
from typing import Any, get_args, get_type_hints

from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf

from ..errors import ConfigError
from ..runtime import DEVICES

DATA_SOURCES = ("synthetic", "robobarista", "dme_npy")
CONTEXT_VARIANTS = ("none", "start_pose", "embedding", "full")
ACTIVATIONS = ("relu", "tanh", "sigmoid", "elu", "leaky_relu")
NEGATIVES = ("most_violating", "all")
GENERATORS = ("flow", "rnn_mdn")  # what a packaged model answers with
STARTS = ("nn", "pool")  # where a decoder starts: the DME neighbour's first waypoint, or the pool pick's
SELECTIONS = ("none", "self", "pool")  # which samples it returns: all, MBR against them, against the pool


# Upper bounds of the keys that set how much work a stage does (steps, epochs, sizes, counts):
# at least 10x the largest value in params.yaml, pipelines/real/params.yaml and conf/, so no real
# setting comes near them, while a slip (an extra digit or six: epochs=100000000) is refused at
# start-up instead of running for ever or exhausting memory.
MAX_STEPS = 1_000_000  # optimiser steps (train_encoder.iterations: 20000)
MAX_EPOCHS = 10_000  # decoder epochs (train_decoder.epochs: 100)
MAX_WIDTH = 10_000  # layer widths, embedding and feature sizes, batch sizes (largest: 512)
MAX_LAYERS = 100  # stacked layers or blocks (largest: 3)
MAX_MIXTURES = 1_000  # mixture components (largest: 10)
MAX_SAMPLES = 1_000  # trajectories generated per pair in an evaluation (largest: 10)
MAX_COUNT = 10_000  # candidates, draws, pairs, users, objects (largest: 250)
MAX_DEMOS = 100_000  # synthetic demonstrations (1225)
MAX_WAYPOINTS = 1_000  # waypoints or integration steps of one trajectory (largest: 25)
MAX_POINTS = 100_000  # synthetic points per part (400)
MAX_GRID_CELLS = 100  # cells per side of the occupancy grid, cubed (10)
MAX_FIGURES = 1_000  # test pairs drawn (6)
MAX_FOLDS = 100  # cross-validation folds (5)
MAX_RESAMPLES = 100_000  # bootstrap resamples (2000)
MAX_THREADS = 1_024
MAX_LIMIT_BYTES = 1 << 40  # the data limits' own ceiling, 1 TiB (data.max_extract_bytes: 1 GiB)
MAX_LIMIT_MEMBERS = 100_000_000  # (data.max_members: 50000)
# The interpolation steps set the work from below: a trajectory gets length / step waypoints. 100x
# finer than params.yaml's 1 cm and 5 degrees.
MIN_STEP_M = 1e-4
MIN_STEP_DEG = 0.05


def spec(**meta: Any) -> Any:
    """A field whose value comes from the YAML (no default here), with its allowed range
    (ge/gt/le/lt) or choices, checked by validate()."""
    return field(default=MISSING, metadata=meta)


@dataclass
class PathsConfig:
    root: str = "???"  # the repository root (conf/paths/default.yaml resolves it)
    params: str = "???"  # the pipeline's params file: params.yaml, or pipelines/real/params.yaml
    data: str = "???"
    raw: str = "???"  # download's output: the raw layout, or the imported export
    processed: str = "???"  # preprocess's output (ProcessedDataset)
    dtw: str = "???"  # the DTW-MT matrix of all demonstrations (train_encoder, kept between runs)
    contexts: str = "???"  # export_contexts's output (Contexts)
    bundle: str = "???"  # package's output: the model bundle generate and the MLflow model read
    models: str = "???"
    reports: str = "???"
    figures: str = "???"
    metrics: str = "???"
    logs: str = "???"  # Hydra multirun folders and other scratch, git-ignored
    shared: str = "???"  # ../shared beside the repository (real data, specs)


@dataclass
class SyntheticConfig:
    # Sizes of the real Robobarista dataset (Sung et al.): 116 objects, 249 parts,
    # 250 instructions, 1225 demonstrations by 71 users.
    n_objects: int = spec(ge=1, le=MAX_COUNT)
    n_parts: int = spec(ge=1, le=MAX_COUNT)
    n_instructions: int = spec(ge=1, le=2 * MAX_COUNT)
    n_demos: int = spec(ge=1, le=MAX_DEMOS)
    n_users: int = spec(ge=1, le=MAX_COUNT)
    min_waypoints: int = spec(ge=3, le=MAX_WAYPOINTS)  # crowd-sourced demos have 3 to 20 raw waypoints
    max_waypoints: int = spec(ge=3, le=MAX_WAYPOINTS)
    sloppy_fraction: float = spec(ge=0.0, le=1.0)  # share of noisy / wrong demonstrations
    points_per_part: int = spec(ge=1, le=MAX_POINTS)
    # Difficulty: without it the six families separate cleanly and retrieval on synthetic data
    # is near perfect, so synthetic results would predict nothing about real ones. The
    # defaults bring the DME's nearest-neighbour accuracy close to the real export's.
    family_overlap: float = spec(
        ge=0.0, le=1.0
    )  # share of look-alike parts (half that of push-down levers): geometry alone does not tell the motion
    user_style: float = spec(
        ge=0.0, le=3.0
    )  # spread of each user's persistent habits (0: all alike, 1: a real-like crowd): demos of one part differ
    instruction_ambiguity: float = spec(ge=0.0, le=1.0)  # share of vague steps whose wording fits several families
    part_pose_spread: float = spec(
        ge=0.0, le=180.0
    )  # degrees a part may turn about the vertical: parts do not all face the robot


@dataclass
class DataConfig:
    source: str = spec(choices=DATA_SOURCES)  # one of DATA_SOURCES; set by choosing data=<source>
    strict: bool = MISSING  # true: a malformed demonstration is an error, not a skipped file
    test_fraction: float = spec(gt=0.0, lt=1.0)  # share of objects (or pairs) held out when no folds.json
    max_file_bytes: int = spec(
        ge=1, le=MAX_LIMIT_BYTES
    )  # preprocess: a larger raw file (demonstration, cloud, yaml) is refused unread
    # download: most bytes of files and entries (files, folders, links) an archive or a data.path
    # folder may hold; checked from the headers before anything is written, again on the bytes written
    max_extract_bytes: int = spec(ge=1, le=MAX_LIMIT_BYTES)
    max_members: int = spec(ge=1, le=MAX_LIMIT_MEMBERS)
    synthetic: SyntheticConfig = field(default_factory=SyntheticConfig)
    url: str | None = None  # robobarista: archive to download
    sha256: str | None = None  # robobarista: the archive's checksum (required with url)
    path: str | None = None  # robobarista: a copy on disk; dme_npy: the export folder (null or missing: download)
    file_sha256: dict[str, str] = field(default_factory=dict)  # dme_npy: checksum per file, local or downloaded
    # dme_npy download, used when `path` is null or its folder is not there;
    # URL = <dme_base_url>/<dme_repo>/<dme_commit>/<dme_dir>/<file>, each file checked by file_sha256
    dme_repo: str | None = None  # owner/name on GitHub: the export's public home
    dme_commit: str | None = None  # pinned, 40 hex digits: the same bytes on every machine
    dme_dir: str = ""  # the four files' folder in that repository ("" = its root)
    # raw-file host (https://raw.githubusercontent.com); a mirror, GitHub's LFS host
    # (https://media.githubusercontent.com/media) or a test's local server instead
    dme_base_url: str | None = None


@dataclass
class PreprocessConfig:
    grid_cells: int = spec(ge=1, le=MAX_GRID_CELLS)  # each occupancy grid is grid_cells^3 voxels (thesis 4-1-1)
    voxel_sizes: list[float] = spec(gt=0.0)  # metres
    interp_step_m: float = spec(ge=MIN_STEP_M)  # interpolate every 1 cm ...
    interp_step_deg: float = spec(ge=MIN_STEP_DEG)  # ... or 5 degrees (Robobarista / DME preprocessing)
    encoder_waypoints: int = spec(ge=2, le=MAX_WAYPOINTS)  # the DME's trajectory input (thesis 4-1-3)
    decoder_waypoints: int = spec(ge=2, le=MAX_WAYPOINTS)  # the RNN's sequence length (thesis 5-2)


@dataclass
class EncoderConfig:
    embed_dim: int = spec(ge=1, le=MAX_WIDTH)  # M, the shared embedding size (thesis 4-2)
    h_pc: int = spec(ge=1, le=MAX_WIDTH)
    h_lang: int = spec(ge=1, le=MAX_WIDTH)
    h_pair: int = spec(ge=1, le=MAX_WIDTH)
    h_traj1: int = spec(ge=1, le=MAX_WIDTH)
    h_traj2: int = spec(ge=1, le=MAX_WIDTH)
    activation: str = spec(choices=ACTIVATIONS)


@dataclass
class TrainEncoderConfig:
    iterations: int = spec(ge=1, le=MAX_STEPS)
    batch_size: int = spec(ge=1, le=MAX_WIDTH)
    lr: float = spec(gt=0.0)
    lr_decay: float = spec(gt=0.0, le=1.0)  # multiplied every decay_every steps ("a small decay", 4-4)
    decay_every: int = spec(ge=1)
    negatives: str = spec(choices=NEGATIVES)  # "all" dissimilar demos (thesis found better) or "most_violating"
    t_s: float = spec(gt=0.0)  # similar: DTW-MT to the optimal demo below t_S
    t_d: float = spec(gt=0.0)  # dissimilar: DTW-MT above t_D
    margin_scale: float = spec(ge=0.0)  # alpha of Equation 4-3
    eval_every: int = spec(ge=1)
    checkpoint_every: int = spec(ge=1)


@dataclass
class DecoderConfig:
    hidden_size: int = spec(ge=1, le=MAX_WIDTH)
    num_layers: int = spec(ge=1, le=MAX_LAYERS)
    eps: float = spec(gt=0.0)  # Sigma = L L^T + eps I (Equation 3-12)


@dataclass
class TrainDecoderConfig:
    epochs: int = spec(ge=1, le=MAX_EPOCHS)
    batch_size: int = spec(ge=1, le=MAX_WIDTH)
    lr: float = spec(gt=0.0)
    lr_decay: float = spec(gt=0.0, le=1.0)  # per epoch
    clip: float = spec(gt=0.0)  # gradients clipped to [-clip, clip]
    n_hallucinated: int = spec(ge=1, le=MAX_COUNT)  # per initial gripper status (Table 5-1)
    bias: float = spec(ge=0.0)  # sampling bias b for the synthesis tables
    n_samples: int = spec(ge=1, le=MAX_SAMPLES)  # generated trajectories per test pair (the tables average them)
    # context variants trained for Table 5-3 (the main model, `context`, is always trained)
    variants: list[str] = spec(choices_each=CONTEXT_VARIANTS)
    n_figures: int = spec(ge=0, le=MAX_FIGURES)  # test pairs drawn in the synthesis figure
    # Early stopping: validation groups carved out of the training pairs, training stops once
    # their loss has not improved for `patience` epochs and keeps the best epoch's weights
    # (0: every epoch on all training pairs, the thesis's protocol). The test split is never read.
    patience: int = spec(ge=0)
    val_fraction: float = spec(gt=0.0, lt=1.0)


@dataclass
class AblationsConfig:
    # Each job trains one decoder for fewer epochs than the main run (stated in the table), so
    # the default sweep of 10 jobs costs a fraction of it (docs/benchmarks.md has the times).
    epochs: int = spec(ge=1, le=MAX_EPOCHS)
    n_samples: int = spec(ge=1, le=MAX_SAMPLES)  # generated trajectories per test pair


@dataclass
class GroupsConfig:
    # How pairs of the DME export (no object ids) are grouped so no object sits on both sides
    # of a split (trajsynth.data.groups); data with object ids groups by object.
    adjacent_corr: float = spec(ge=-1.0, le=1.0)  # consecutive pair rows this alike are one object
    duplicate_corr: float = spec(ge=-1.0, le=1.0)  # any two clouds this alike are one part
    same_instruction: bool = MISSING  # pairs with word-for-word the same instruction go together
    # demonstrations whose every waypoint position is this close (m, per coordinate) are copies: a
    # fold learns from no copy of a held-out demonstration (trajsynth.data.copies)
    copy_tolerance_m: float = spec(ge=0.0)


@dataclass
class FlowEvalConfig:
    # The whole-trajectory flow-matching generator (trajsynth.inference.flow; fitted by
    # trajsynth.training.flow_training): rows flow_mbr and flow_rmbr of the headline table, each
    # with its noise scale chosen on validation.
    enabled: bool = MISSING
    iterations: int = spec(ge=1, le=MAX_STEPS)  # optimiser steps per fold
    batch_size: int = spec(ge=1, le=MAX_WIDTH)
    lr: float = spec(gt=0.0)
    hidden: int = spec(ge=1, le=MAX_WIDTH)  # the velocity MLP's width
    blocks: int = spec(ge=0, le=MAX_LAYERS)  # its residual blocks
    dropout: float = spec(ge=0.0, lt=1.0)
    feature_dim: int = spec(ge=1, le=MAX_WIDTH)  # PCA components of the raw features it is conditioned on
    feature_scale: float = spec(gt=0.0)  # their overall standard deviation as the flow sees them
    noise_grid: list[float] = spec(ge=0.0)  # starting-noise scales tried (its sampling bias); validation picks one
    mbr_candidates: int = spec(ge=1, le=MAX_COUNT)  # samples flow_mbr selects among
    rmbr_candidates: int = spec(ge=1, le=MAX_COUNT)  # samples flow_rmbr selects among (as the control)
    sample_steps: int = spec(ge=1, le=MAX_WAYPOINTS)  # Euler steps from noise to a trajectory


@dataclass
class DecodingConfig:
    # One way the trained decoder answers (trajsynth.inference.decoding): a row
    # rnn_mdn_<variant>_<name> of the headline table, its sampling bias chosen on validation.
    name: str = "???"
    start: str = spec(choices=STARTS)  # the DME neighbour's first waypoint, or the pool pick's
    selection: str = spec(choices=SELECTIONS)  # all samples, or MBR against them / the pool
    n_candidates: int = spec(ge=1, le=MAX_COUNT)  # samples drawn per pair


@dataclass
class EvaluateConfig:
    # The cross-validated evaluation (stages crossval and headline): grouped folds, a
    # validation split carved out of each fold's training pairs, every choice made on it.
    n_folds: int = spec(ge=2, le=MAX_FOLDS)
    fold: int = spec(ge=0)  # the fold one job scores (the sweep sets it: conf/hparams_search/crossval.yaml)
    val_fraction: float = spec(gt=0.0, lt=1.0)  # share of a fold's training groups held for validation
    models: list[str] = spec(choices_each=CONTEXT_VARIANTS)  # decoder variants scored
    # DME steps per fold, at most: the snapshot (every train_encoder.eval_every steps) whose nearest
    # neighbours are closest to the validation experts is kept. On fold 0 of the real export the
    # validation NN DTW-MT was 16.0 / 16.5 / 15.9 / 17.4 after 2k / 4k / 8k / 20k steps.
    encoder_iterations: int = spec(ge=1, le=MAX_STEPS)
    # stop a fold's encoder once its validation retrieval has not improved for this many steps (0 = never)
    encoder_patience: int = spec(ge=0)
    max_epochs: int = spec(ge=1, le=MAX_EPOCHS)  # decoder epochs at most; early stopping on validation loss ends sooner
    patience: int = spec(ge=1)  # epochs without a better validation loss before stopping
    bias_grid: list[float] = spec(ge=0.0)  # sampling biases tried; validation picks one
    n_samples: int = spec(ge=1, le=MAX_SAMPLES)  # generated trajectories per pair (scores average them)
    k: int = spec(ge=2, le=MAX_COUNT)  # neighbours of the k-NN medoid baseline
    chance_draws: int = spec(ge=1, le=MAX_COUNT)
    # The retrieved pool (baseline raw_pool_mbr and the pool decodings): the demonstrations of the
    # pool_pairs raw-feature nearest training pairs, each weighted exp((cos - best cos) / temperature).
    pool_pairs: int = spec(ge=1, le=MAX_COUNT)
    pool_temperature: float = spec(gt=0.0)
    # Each fold chooses its pool among these (every pairs x temperature) on its own validation pairs
    pool_pairs_grid: list[int] = spec(ge=1, le=MAX_COUNT)
    pool_temperature_grid: list[float] = spec(gt=0.0)
    control_candidates: int = spec(ge=1, le=MAX_COUNT)  # random demonstrations the generator-free control selects among
    decodings: list[DecodingConfig] = MISSING
    guided: bool = MISSING  # also train the retrieval-conditioned decoder (context + the pool pick's trajectory)
    bootstrap_resamples: int = spec(ge=100, le=MAX_RESAMPLES)  # of the 95% intervals
    # Which draw of the folds' training randomness (the folds themselves never change): fold k trains
    # with seed + k + TRAINING_DRAW_STRIDE * training_draw. 0 is the committed headline; the seed
    # spread (reports/real/seed_spread.csv) reruns the folds with 1 and 2.
    training_draw: int = spec(ge=0, le=MAX_COUNT)
    groups: GroupsConfig = field(default_factory=GroupsConfig)
    flow: FlowEvalConfig = field(default_factory=FlowEvalConfig)


@dataclass
class PackageConfig:
    # What the `package` stage bundles and registers (trajsynth.generation): the train_flow
    # flow and the train_decoder model of `variant`, answering with `generator` and the decoding
    # below unless a request changes them. The defaults are what the real export's validation
    # pairs chose (reports/real/validation.csv): flow_rmbr, its noise scale the folds' median.
    generator: str = spec(choices=GENERATORS)  # which one answers by default
    variant: str = spec(choices=CONTEXT_VARIANTS)
    # How it answers: the name of an evaluate.decodings entry, whose start, selection and candidate
    # count the bundle takes (rnn_mdn's row rnn_mdn_<variant>_<decoding>); the flow takes its
    # selection with evaluate.flow's candidate count for it (self: flow_mbr, pool: flow_rmbr).
    decoding: str = MISSING
    bias: float = spec(ge=0.0)  # rnn_mdn's sampling bias
    noise_scale: float = spec(gt=0.0)  # the flow's: its starting noise's scale
    max_samples: int = spec(ge=1, le=MAX_COUNT)  # the most trajectories one request may ask for
    registered_name: str = MISSING  # the name in the MLflow model registry


@dataclass
class GenerateConfig:
    # `python src/generate.py` / `trajsynth-generate`: trajectories for one point cloud and instruction.
    model: str = MISSING  # default: the pipeline's paths.bundle; a bundle folder; models:/trajsynth/3; runs:/<id>/model
    point_cloud: str | None = None  # a point-cloud CSV in the raw Robobarista format (x,y,z[,r,g,b])
    instruction: str | None = None  # the instruction as text
    grid: str | None = None  # export models: a .npy/.csv of grid rows (the export's pc_data_248.npy works)
    grid_row: int = spec(ge=0)
    bow: str | None = None  # export models: a .npy/.csv of bag-of-words rows (l_data_248.npy)
    bow_row: int = spec(ge=0)
    n_samples: int = spec(ge=1, le=MAX_COUNT)  # trajectories written (at most the model's max_samples)
    generator: str | None = None  # null: the model's; flow | rnn_mdn
    start: str | None = None  # null: the model's; nn | pool
    selection: str | None = None  # null: the model's; none | self | pool
    n_candidates: int | None = None  # null: the model's
    bias: float | None = None  # null: the model's
    noise_scale: float | None = None  # null: the model's
    out: str = MISSING  # output folder (relative to where the command runs)
    figures: bool = MISSING  # the 3-D figure and the interactive page


@dataclass
class TrackingConfig:
    uri: str | None = MISSING  # null: MLFLOW_TRACKING_URI, else the embedded SQLite store
    experiment: str = MISSING
    connect_timeout_s: float = spec(gt=0.0)  # an unreachable server fails within this
    fallback_local: bool = MISSING  # true: record locally when the server is down


@dataclass
class Config:
    stage: str = "???"
    seed: int = MISSING  # every random source derives from it
    # The profile (conf/profile) these values come from: "none" for the full sizes. A profile sets
    # it with its values, so a report, model card or registered model of a quick look says so.
    profile_name: str = "none"
    threads: int = spec(
        ge=0, le=MAX_THREADS
    )  # torch/numba threads per process; 0 = auto (trajsynth.runtime.resolve_threads)
    device: str = spec(choices=DEVICES)  # where torch trains and generates; auto = CUDA if seen
    paths: PathsConfig = field(default_factory=PathsConfig)
    data: DataConfig = field(default_factory=DataConfig)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    train_encoder: TrainEncoderConfig = field(default_factory=TrainEncoderConfig)
    decoder: DecoderConfig = field(default_factory=DecoderConfig)
    train_decoder: TrainDecoderConfig = field(default_factory=TrainDecoderConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    ablations: AblationsConfig = field(default_factory=AblationsConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
    package: PackageConfig = field(default_factory=PackageConfig)
    generate: GenerateConfig | None = None  # only the generate entry point (conf/generate.yaml) sets it
    # auto: the pipeline's folders under DVC (dvc repro, dvc exp run), else the run's own folder under
    # logs/runs (trajsynth.stage.run_folder); pipeline: the pipeline's folders, for scripts that
    # chain stages by hand. Not a tracked value: where a run writes changes none of its numbers.
    outputs: str = field(default="auto", metadata={"choices": ("auto", "pipeline")})
    ablation: str = "default"  # the name of the ablation a job runs (set by conf/ablation/*.yaml)
    sweep_summary: str | None = None  # where a multirun also writes its summary table
    # A resubmitted sweep runs only the jobs it lacks: a job that finished before (same commit, config
    # and inputs, outputs intact) is taken over (trajsynth.tracking.finished_jobs). true: run it again.
    rerun_finished: bool = False
    # Decoder knobs a sweep varies, top-level so `-m dropout=0,0.2` works as written.
    alpha: float = spec(ge=0.0)  # weight of NLL_trans (Equation 3-15)
    beta: float = spec(ge=0.0)  # weight of NLL_rot
    gamma: float = spec(ge=0.0)  # weight of NLL_gripper (thesis 5-4-1)
    dropout: float = spec(ge=0.0, lt=1.0)  # on the LSTM outputs; 0.2 = the thesis's keep 0.8
    n_mix_trans: int = spec(ge=1, le=MAX_MIXTURES)  # M translation components
    n_mix_rot: int = spec(ge=1, le=MAX_MIXTURES)  # N rotation components
    context: str = spec(choices=CONTEXT_VARIANTS)  # none | start_pose | embedding | full (Table 5-3)


def register_schema() -> None:
    """Store :class:`Config` in Hydra's ConfigStore as ``trajsynth_schema``."""
    from hydra.core.config_store import ConfigStore  # lazy: library code validates without Hydra loaded

    ConfigStore.instance().store(name="trajsynth_schema", node=Config)


def _allowed(meta: dict) -> str:
    if "choices" in meta or "choices_each" in meta:
        return " | ".join(meta.get("choices", meta.get("choices_each")))
    bounds = [f"x {op} {meta[k]}" for k, op in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")) if k in meta]
    return " and ".join(bounds)


def _ok(value: Any, meta: dict) -> bool:
    if "choices" in meta:
        return value in meta["choices"]
    if "choices_each" in meta:
        return all(v in meta["choices_each"] for v in value)
    values = value if isinstance(value, (list, tuple)) else [value]
    return len(values) > 0 and all(
        ("ge" not in meta or v >= meta["ge"])
        and ("gt" not in meta or v > meta["gt"])
        and ("le" not in meta or v <= meta["le"])
        and ("lt" not in meta or v < meta["lt"])
        for v in values
    )


def _walk(obj: Any, prefix: str = "") -> None:
    for f in fields(obj):
        value = getattr(obj, f.name)
        key = prefix + f.name
        if is_dataclass(value):
            _walk(value, key + ".")
        elif isinstance(value, list) and value and all(is_dataclass(v) for v in value):
            for i, v in enumerate(value):
                _walk(v, f"{key}[{i}].")
        elif f.metadata and not _ok(value, f.metadata):
            raise ConfigError(key, f"got {value!r}; allowed: {_allowed(f.metadata)}")


def _check_generate(g: GenerateConfig) -> None:
    """generate's optional overrides of the model's decoding: null, or a value the decodings allow."""
    for key, ok, allowed in (
        ("generator", g.generator in (None, *GENERATORS), " | ".join(GENERATORS)),
        ("start", g.start in (None, *STARTS), " | ".join(STARTS)),
        ("selection", g.selection in (None, *SELECTIONS), " | ".join(SELECTIONS)),
        ("n_candidates", g.n_candidates is None or 1 <= g.n_candidates <= MAX_COUNT, f"x >= 1 and x <= {MAX_COUNT}"),
        ("bias", g.bias is None or g.bias >= 0, "x >= 0.0"),
        ("noise_scale", g.noise_scale is None or g.noise_scale > 0, "x > 0.0"),
    ):
        if not ok:
            raise ConfigError(f"generate.{key}", f"got {getattr(g, key)!r}; allowed: null (the model's) or {allowed}")


def suggest_key(key: str) -> str | None:
    """The schema's key nearest to a mistyped dotted ``key`` among its siblings (``dropoutt`` ->
    ``dropout``), or None."""
    cls, parts = Config, key.split(".")
    for part in parts[:-1]:
        inner = [
            a for a in get_args(get_type_hints(cls).get(part)) or (get_type_hints(cls).get(part),) if is_dataclass(a)
        ]
        if not inner:
            return None
        cls = inner[0]
    near = get_close_matches(parts[-1], list(get_type_hints(cls)), n=1)
    return ".".join([*parts[:-1], near[0]]) if near else None


def check_keys(cfg: DictConfig, cls: type = None, prefix: str = "") -> None:
    """Refuse a key the schema does not have (``+foo=1``, ``+train_decoder.epoch=3``): Hydra's ``+``
    appends one even to a structured config, and it would be ignored. ``hydra`` is Hydra's own."""
    cls = cls or Config
    hints = get_type_hints(cls)
    for key in cfg.keys():
        if not prefix and key == "hydra":
            continue
        name = f"{prefix}{key}"
        if key not in hints:
            near = suggest_key(name)  # a sibling: the likely typo
            raise ConfigError(name, "no such key" + (f"; did you mean {near}?" if near else ""))
        inner = [a for a in (get_args(hints[key]) or (hints[key],)) if is_dataclass(a)]
        node = cfg._get_node(key)
        if inner and isinstance(node, DictConfig) and not node._is_none():
            check_keys(node, inner[0], name + ".")
        elif inner and isinstance(node, ListConfig):
            for i, item in enumerate(node):
                if isinstance(item, DictConfig):
                    check_keys(item, inner[0], f"{name}[{i}].")


def validate(cfg: DictConfig | Config) -> Config:
    """Unknown keys refused, then range and choice checks beyond types; returns the typed
    :class:`Config`.

    Raises :class:`ConfigError` naming the first offending key and what is allowed.
    """
    if isinstance(cfg, DictConfig):
        check_keys(cfg)
    c: Config = OmegaConf.to_object(cfg) if isinstance(cfg, DictConfig) else cfg
    _walk(c)
    s, d, t = c.data.synthetic, c.data, c.train_encoder
    if s.min_waypoints > s.max_waypoints:
        raise ConfigError("data.synthetic.min_waypoints", f"got {s.min_waypoints} > max_waypoints {s.max_waypoints}")
    if s.n_parts < s.n_objects:
        raise ConfigError(
            "data.synthetic.n_parts", f"got {s.n_parts} < n_objects {s.n_objects}; every object has a part"
        )
    if not s.n_parts <= s.n_instructions <= 2 * s.n_parts:
        raise ConfigError(
            "data.synthetic.n_instructions",
            f"got {s.n_instructions}; allowed: n_parts ({s.n_parts}) to "
            f"2 * n_parts (a part has one or two manual steps)",
        )
    if s.n_users > s.n_demos:
        raise ConfigError("data.synthetic.n_users", f"got {s.n_users} > n_demos {s.n_demos}; every user gives a demo")
    if t.t_s > t.t_d:
        raise ConfigError("train_encoder.t_s", f"got {t.t_s} > t_d {t.t_d}; allowed: t_s <= t_d")
    if c.alpha + c.beta + c.gamma <= 0:
        raise ConfigError("alpha", "alpha + beta + gamma must be > 0 (Equation 3-15)")
    if c.evaluate.fold >= c.evaluate.n_folds:
        raise ConfigError(
            "evaluate.fold", f"got {c.evaluate.fold}; allowed: 0 <= fold < evaluate.n_folds ({c.evaluate.n_folds})"
        )
    if c.generate is not None:  # only the generate entry point has this section
        _check_generate(c.generate)
    names = [x.name for x in c.evaluate.decodings]
    if len(set(names)) != len(names):
        raise ConfigError("evaluate.decodings", f"names must be unique, got {names}")
    if c.package.decoding not in names:
        raise ConfigError(
            "package.decoding", f"got {c.package.decoding!r}; allowed: an evaluate.decodings name {names}"
        )
    if d.source == "robobarista" and not (d.url or d.path):
        raise ConfigError("data.url", "data=robobarista needs data.url (with data.sha256) or data.path, a copy on disk")
    if d.source == "robobarista" and d.url and not d.sha256:
        raise ConfigError("data.sha256", "data.url needs the archive's sha256 (64 hex digits)")
    if d.source == "dme_npy" and not d.path:  # no local copy: the download settings must be there
        for key in ("dme_repo", "dme_commit", "dme_base_url", "file_sha256"):
            if not getattr(d, key):
                raise ConfigError(
                    f"data.{key}",
                    "data=dme_npy without data.path downloads the export and needs it (conf/data/dme_npy.yaml sets it)",
                )
    return c


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted-key view of a config, for MLflow params."""
    out: dict[str, Any] = {}
    items = (
        ((f.name, getattr(obj, f.name)) for f in fields(obj))
        if is_dataclass(obj)
        else (obj.items() if isinstance(obj, dict) else [])
    )
    for k, v in items:
        key = f"{prefix}{k}"
        if is_dataclass(v) or isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out
