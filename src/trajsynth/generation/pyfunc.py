"""The bundle as an ``mlflow.pyfunc`` model: logged by the ``package`` stage, registered as
``trajsynth``, served by ``mlflow models serve``.

A request is a table, one row per query, with either ``point_cloud`` (a list of [x, y, z]) or
``pc_grid`` (the export's grid row), and either ``instruction`` (text) or ``bow`` (the export's
bag-of-words row). Params (all optional): ``n_samples``, ``seed``, ``generator`` (flow |
rnn_mdn), ``noise_scale`` (the flow's), ``bias``, ``start`` (the RNN-MDN's), ``selection``,
``n_candidates``; a value left at its default (-1 / "" / 0) takes the bundle's.
The answer has one row per trajectory (:func:`answer_records`). A request the model cannot
answer raises an ``MlflowException`` with INVALID_PARAMETER_VALUE, which the scoring server
returns as a 400 with the message: that includes a request over the limits of its size (rows,
points, samples x candidates), refused before any work is done. A request that runs past its
time limit (:func:`request_deadline`) is stopped between two units of work with
DEADLINE_EXCEEDED, a 504 with the message.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

try:
    import mlflow.pyfunc

    PythonModel = mlflow.pyfunc.PythonModel
except ImportError:  # pragma: no cover - mlflow is a dependency; this keeps the module importable alone
    PythonModel = object

from mlflow.environment_variables import MLFLOW_SCORING_SERVER_REQUEST_TIMEOUT
from mlflow.exceptions import MlflowException
from mlflow.models import ModelSignature
from mlflow.protos.databricks_pb2 import DEADLINE_EXCEEDED, INVALID_PARAMETER_VALUE
from mlflow.types.schema import Array, ColSpec, DataType, ParamSchema, ParamSpec, Schema

from ..config.schema import GENERATORS
from ..data.records import POSE
from ..inference.decoding import Decoding
from .bundle import ModelBundle
from .generate import (
    Deadline,
    Generated,
    RequestTimeoutError,
    check_request,
    generate,
    gripper_names,
    request_decoding,
    resolve_options,
)
from .query import InputError, Query, check_points, cloud_grid, export_row, instruction_bow

MAX_ROWS = 100  # queries in one request (each is retrieved and answered on its own)
# The scoring server answers 504 at MLFLOW_SCORING_SERVER_REQUEST_TIMEOUT but cannot stop the
# thread that runs predict (nor tell it that the client has gone): predict stops itself this
# long before, so that the client gets its message and the server its thread back.
DEADLINE_MARGIN_S = 10.0

DEFAULT_PARAMS = {
    "n_samples": 5,
    "seed": 0,
    "generator": "",
    "noise_scale": -1.0,
    "bias": -1.0,
    "start": "",
    "selection": "",
    "n_candidates": 0,
}


def answer_records(g: Generated, request: int = 0) -> list[dict]:
    """One dict per trajectory: ``request``, ``sample``, ``waypoints`` (T lists of x y z qx qy qz qw),
    ``gripper`` (T statuses), ``log_likelihood`` (None for the flow, which has none)."""
    names = gripper_names(g.trajectories)
    return [
        {
            "request": request,
            "sample": i,
            "waypoints": t[:, POSE].round(9).tolist(),
            "gripper": names[i],
            "log_likelihood": None if np.isnan(g.log_likelihood[i]) else round(float(g.log_likelihood[i]), 6),
        }
        for i, t in enumerate(g.trajectories)
    ]


def row_query(bundle: ModelBundle, row: dict, i: int) -> Query:
    """One request row -> :class:`Query`, refusing what is missing or malformed (naming the row)."""

    def given(key):
        v = row.get(key)
        return v is not None and not (isinstance(v, float) and np.isnan(v)) and not (isinstance(v, str) and v == "")

    where = f"request row {i}"
    if given("point_cloud"):
        try:
            points = np.asarray([np.asarray(p, dtype=np.float64) for p in row["point_cloud"]])
        except (TypeError, ValueError):  # ragged rows, or not numbers
            raise InputError(f"{where}: point_cloud must be a list of [x, y, z] numbers, rows of one length") from None
        pc, cloud = cloud_grid(points, bundle.grid, f"{where}: point_cloud"), points[:, :3]
    elif given("pc_grid"):
        pc, cloud = export_row(row["pc_grid"], bundle.pc_dim, f"{where}: pc_grid"), None
    else:
        raise InputError(f"{where}: needs point_cloud (a list of [x, y, z]) or pc_grid")
    if given("instruction"):
        bow = instruction_bow(str(row["instruction"]), bundle.vocabulary)
    elif given("bow"):
        bow = export_row(row["bow"], bundle.bow_dim, f"{where}: bow")
    else:
        raise InputError(f"{where}: needs instruction (text) or bow")
    if pc.shape[0] != bundle.pc_dim:
        raise InputError(f"{where}: the grid has {pc.shape[0]} values, the model takes {bundle.pc_dim}")
    return Query(pc, bow, cloud, str(row.get("instruction") or ""))


def unset_to_none(params: dict) -> dict:
    """MLflow's typed params have no null: a request that leaves an option at its
    :data:`DEFAULT_PARAMS` marker ("" for a name, -1 for a number, 0 for a count) means the
    model's own; that is None here, as everywhere else a request meets the bundle."""
    markers = {k: v for k, v in DEFAULT_PARAMS.items() if k not in ("n_samples", "seed")}
    return {k: None if k in markers and v == markers[k] else v for k, v in params.items()}


def request_options(bundle: ModelBundle, params: dict | None) -> dict:
    p = unset_to_none({**DEFAULT_PARAMS, **(params or {})})
    n = p["n_candidates"]
    decoding = request_decoding(bundle, start=p["start"], selection=p["selection"], n_candidates=n and int(n))
    return {
        "n_samples": int(p["n_samples"]),
        "seed": int(p["seed"]),
        "decoding": decoding,
        "bias": None if p["bias"] is None else float(p["bias"]),
        "generator": None if p["generator"] is None else str(p["generator"]),
        "noise_scale": None if p["noise_scale"] is None else float(p["noise_scale"]),
    }


def check_size(bundle: ModelBundle, rows: list[dict], options: dict) -> None:
    """Refuse a request of more than :data:`MAX_ROWS` rows, a point cloud of more than the
    points' limit in any row, or options (all its rows together) over generate's limits,
    before any row is read."""
    if len(rows) > MAX_ROWS:
        raise InputError(f"request: {len(rows)} rows, over the limit of {MAX_ROWS} rows per request")
    for i, row in enumerate(rows):
        cloud = row.get("point_cloud")
        check_points(len(cloud) if hasattr(cloud, "__len__") else 0, f"request row {i}: point_cloud")
    keys = ("decoding", "bias", "generator", "noise_scale")
    resolved = resolve_options(bundle, *(options[k] for k in keys))
    check_request(bundle, options["n_samples"], *resolved, rows=len(rows))


def request_deadline() -> Deadline:
    """The time a request may run: the scoring server's request timeout (its environment
    variable, which ``mlflow models serve`` sets for its workers; 60 s by default) less
    :data:`DEADLINE_MARGIN_S`, and at least half of it. It runs from predict's start: the
    server's reading and parsing of the body come before, unseen here."""
    timeout = float(MLFLOW_SCORING_SERVER_REQUEST_TIMEOUT.get())
    return Deadline(max(timeout - DEADLINE_MARGIN_S, timeout / 2))


def predict(
    bundle: ModelBundle, model_input: pd.DataFrame, params: dict | None = None, deadline: Deadline | None = None
) -> pd.DataFrame:
    """The answers to every row of a request; the request's size and every row are checked
    before the first row is answered, and ``deadline`` (none: no limit) between units of work."""
    options = request_options(bundle, params)
    rows = model_input.to_dict(orient="records")
    check_size(bundle, rows, options)
    deadline = deadline or Deadline()
    records = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unknown words: the CLI warns; a server answers with the known ones
        queries = [row_query(bundle, row, i) for i, row in enumerate(rows)]
        for i, query in enumerate(queries):
            try:
                records += answer_records(generate(bundle, query, **options, deadline=deadline), request=i)
            except RequestTimeoutError as e:
                raise RequestTimeoutError(f"request row {i}: {e}") from None
    return pd.DataFrame.from_records(records)


def warm_up(bundle: ModelBundle) -> list[str]:
    """Answer one small made-up request with each generator the bundle holds and throw the answers
    away, so that the first real request does not pay for numba's compilation (or its cache's
    load) and torch's first calls. Returns the generators warmed."""
    pc = np.ones(bundle.pc_dim, dtype=np.float32)  # any valid query takes the same code paths
    bow = np.zeros(bundle.bow_dim, dtype=np.float32)
    bow[0] = 1.0
    d = bundle.decoding
    order = [d.generator] + [g for g in GENERATORS if g != d.generator]  # the default first
    warmed = [g for g in order if g == "rnn_mdn" or bundle.flow is not None]
    decoding = Decoding("warm-up", d.start, d.selection, min(d.n_candidates, 2))
    for g in warmed:
        generate(bundle, Query(pc, bow), n_samples=1, decoding=decoding, generator=g)
    return warmed


class TrajsynthModel(PythonModel):
    """``mlflow.pyfunc`` wrapper of a :class:`ModelBundle` (artifact ``bundle``), warmed up at load."""

    def load_context(self, context) -> None:
        self.bundle = ModelBundle.load(context.artifacts["bundle"])
        warm_up(self.bundle)

    def predict(self, context, model_input: pd.DataFrame, params: dict | None = None) -> pd.DataFrame:

        try:
            return predict(self.bundle, model_input, params, request_deadline())
        except InputError as e:
            raise MlflowException(str(e), error_code=INVALID_PARAMETER_VALUE) from None
        except RequestTimeoutError as e:
            raise MlflowException(str(e), error_code=DEADLINE_EXCEEDED) from None


def input_example(bundle: ModelBundle, query: Query) -> pd.DataFrame:
    """A one-row request built from a real query (its point cloud or grid, its instruction or bow)."""
    row = {}
    if bundle.grid is not None and query.points is not None:
        row["point_cloud"] = query.points.round(6).tolist()
    else:
        row["pc_grid"] = query.pc_grid.astype(float).tolist()
    if bundle.vocabulary and query.instruction:
        row["instruction"] = query.instruction
    else:
        row["bow"] = query.bow.astype(float).tolist()
    return pd.DataFrame([row])


def signature():
    """Every input column optional (a row needs one of each pair, checked in predict)."""
    double = DataType.double
    inputs = Schema(
        [
            ColSpec(Array(Array(double)), "point_cloud", required=False),
            ColSpec(Array(double), "pc_grid", required=False),
            ColSpec(DataType.string, "instruction", required=False),
            ColSpec(Array(double), "bow", required=False),
        ]
    )
    outputs = Schema(
        [
            ColSpec(DataType.long, "request"),
            ColSpec(DataType.long, "sample"),
            ColSpec(Array(Array(double)), "waypoints"),
            ColSpec(Array(DataType.string), "gripper"),
            ColSpec(double, "log_likelihood", required=False),  # none for the flow
        ]
    )
    kinds = {int: DataType.long, float: DataType.double, str: DataType.string}
    params = ParamSchema([ParamSpec(k, kinds[type(v)], v) for k, v in DEFAULT_PARAMS.items()])
    return ModelSignature(inputs=inputs, outputs=outputs, params=params)
