"""`python src/generate.py` / `trajsynth-generate`: trajectories for one point cloud and instruction.

    trajsynth-generate generate.point_cloud=data/raw/obj005/pointcloud_obj005_part1 \\
        "generate.instruction='Move the switch to take out the popcorn.'" generate.n_samples=5
    trajsynth-generate experiment=real_data generate.grid=../shared/data/robobarista-dme/pc_data_248.npy \\
        generate.grid_row=17 generate.bow=../shared/data/robobarista-dme/l_data_248.npy generate.bow_row=17

Writes ``generate.out/``: ``trajectory_<i>`` in the raw Robobarista format, ``trajectories.json``
(waypoints, gripper statuses, each one's log-likelihood under the model), ``trajectories.png``
and the self-contained ``trajectories.html``. Bad input ends with one line and exit status 2.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import hydra
from omegaconf import DictConfig

from ..config import register, validate
from ..errors import TrajsynthError
from ..paths import CONF_DIR, ROOT, root_notice

register()


def rebuild_command(bundle_path: str, root: str) -> str:
    """The command that builds the pipeline's bundle at ``bundle_path``: the real pipeline's for
    its own (``experiment=real_data`` puts the models under models/real), else the default one's."""
    real = Path(root) / "models" / "real" / "bundle"
    return "dvc repro pipelines/real/dvc.yaml" if Path(bundle_path).resolve() == real.resolve() else "dvc repro"


def resolve_model(model: str, bundle_path: str, tracking_uri: str, rebuild: str = "dvc repro"):
    """``default`` / a folder (a bundle, or an MLflow model folder) / ``models:/`` / ``runs:/`` -> ModelBundle."""
    # lazy: --help and a bad argument are answered before torch and MLflow load
    from ..errors import why
    from .bundle import ModelBundle, ModelLoadError

    if model == "default":
        model = bundle_path
    path = Path(model)
    is_uri = "://" in model or model.startswith(("models:/", "runs:/"))
    if not is_uri and (path / "bundle.json").exists():
        return ModelBundle.load(path)
    if not is_uri and not (path / "MLmodel").exists():
        hint = f" (run `{rebuild}` to build the pipeline's model)" if model == bundle_path else ""
        raise ModelLoadError(f"generate.model: {model}: neither a model bundle nor an MLflow model{hint}")
    # lazy: --help and a bad argument are answered before torch and MLflow load
    import mlflow

    mlflow.set_tracking_uri(tracking_uri)
    mlflow.set_registry_uri(tracking_uri)
    try:
        loaded = mlflow.pyfunc.load_model(model)
        return loaded.unwrap_python_model().bundle
    except Exception as e:  # the registry, the store and the files all raise their own kinds
        raise ModelLoadError(f"generate.model: {model} does not load ({why(e)})") from None


def read_inputs(g):
    """The point cloud's points (or None), read before anything heavy loads: a file that is
    missing, empty, malformed or not finite is refused in a second, not after the model's load."""
    # lazy: --help and a bad argument are answered before torch and MLflow load
    from .query import read_cloud

    return read_cloud(g.point_cloud) if g.point_cloud else None


def build_query(g, bundle, points=None):
    """The query from generate.point_cloud (its ``points``, read by :func:`read_inputs`) or
    generate.grid, and generate.instruction or generate.bow; warnings (unknown words) become one
    ``warning:`` line each."""
    # lazy: --help and a bad argument are answered before torch and MLflow load
    from .query import InputError, Query, cloud_grid, instruction_bow, read_cloud, read_row_file

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if g.point_cloud:
            points = read_cloud(g.point_cloud) if points is None else points
            pc = cloud_grid(points, bundle.grid, g.point_cloud)
        elif g.grid:
            pc = read_row_file(g.grid, g.grid_row, bundle.pc_dim, "generate.grid")
        else:
            raise InputError("generate.point_cloud: give a point-cloud CSV (or, for an export model, generate.grid)")
        if g.instruction:
            bow = instruction_bow(g.instruction, bundle.vocabulary)
        elif g.bow:
            bow = read_row_file(g.bow, g.bow_row, bundle.bow_dim, "generate.bow")
        else:
            raise InputError("generate.instruction: give the instruction (or, for an export model, generate.bow)")
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return Query(pc, bow, points, g.instruction or "")


def run(c) -> dict:
    """Read the input files, resolve the model, build the query, generate, write; returns the written paths."""
    points = read_inputs(c.generate)  # first: bad input is refused before torch and the model load
    # lazy: --help and a bad argument are answered before torch and MLflow load
    from hydra.utils import to_absolute_path

    from ..runtime import resolve_device, set_threads
    from ..tracking.store import resolve_uri
    from .export import write_outputs
    from .generate import generate, request_decoding

    set_threads(c.threads, use_torch=True)  # float sums depend on the thread count: fix it, as the stages do
    g = c.generate
    rebuild = rebuild_command(c.paths.bundle, c.paths.root)
    bundle = resolve_model(g.model, c.paths.bundle, resolve_uri(c.tracking.uri, c.paths.root), rebuild)
    bundle.to_device(resolve_device(c.device))
    query = build_query(g, bundle, points)
    decoding = request_decoding(bundle, start=g.start, selection=g.selection, n_candidates=g.n_candidates, name="cli")
    out = generate(
        bundle,
        query,
        n_samples=g.n_samples,
        decoding=decoding,
        bias=g.bias,
        seed=c.seed,
        generator=g.generator,
        noise_scale=g.noise_scale,
    )
    return write_outputs(to_absolute_path(g.out), out, query, model=g.model, figures=g.figures)


@hydra.main(config_path=str(CONF_DIR), config_name="generate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    notice = root_notice(ROOT)  # another clone's environment is active (on stdout: stderr is for errors)
    if notice:
        print(notice, flush=True)
    try:
        paths = run(validate(cfg))
    except TrajsynthError as e:
        print("error: " + " ".join(str(e).split()), file=sys.stderr, flush=True)  # one line, always
        raise SystemExit(2) from None
    folder = next(iter(paths.values())).parent
    print(f"[generate] {len(paths)} files in {folder}: {written(paths)}")


def written(paths: dict) -> str:
    """Every file written, the raw-format trajectories as one range: ``trajectory_0 .. trajectory_4, ...``."""
    names = [p.name for p in paths.values()]
    raw = [n for n in names if n.startswith("trajectory_")]
    rest = [n for n in names if n not in raw]
    span = {0: [], 1: raw}.get(len(raw), [f"{raw[0]} .. {raw[-1]} (raw format)"])
    return ", ".join(span + rest)
