"""What every stage script shares: validate, seed, pin threads, open its MLflow run.

A stage script is a thin Hydra entry point::

    @hydra.main(config_path="../conf", config_name="train_encoder", version_base="1.3")
    def main(cfg):
        with run_stage(cfg, inputs=[cfg.paths.processed], use_torch=True) as (c, run):
            metrics = run_train_encoder(c, run)  # the workflow: reads, writes, logs
            log.info(...)
        return metrics["nn/dtw_mt"]  # what a sweeper would optimise

Errors the user can fix (:class:`TrajsynthError`) end the process with one line on stderr
and exit status 2, before any work where they concern the config or the tracking store.
"""

from __future__ import annotations

import functools
import json
import logging
import os
import shutil
import signal
import socket
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from datetime import datetime
from pathlib import Path

from hydra.errors import CompactHydraException
from omegaconf import DictConfig, OmegaConf

from .config import Config, register, validate
from .config.hydra_job import hydra_job, sweep_job
from .config.pipeline import OUTPUT_KEYS, run_folder_paths, run_params, stage_entry
from .errors import TrajsynthError
from .io import WRITTEN
from .numerics import numerics_tags
from .runtime import Terminated, on_sigterm, restore_sigterm, seed_everything, set_threads, sigterm_held
from .tracking.finished_jobs import finished_job, record_finished, record_path, take_over
from .tracking.provenance import (
    cluster_tags,
    config_hash,
    forget_run,
    git_commit,
    hash_inputs,
    mlflow_system_tags,
    record_run,
)
from .tracking.store import check_server, default_uri, open_store, resolve_uri

register()  # the schema and resolvers must be known before Hydra composes
log = logging.getLogger(__name__)


class SweepJobError(TrajsynthError, CompactHydraException):
    """A sweep job's stage failed. Raised rather than exiting, so the launcher goes on with the
    other jobs (Hydra's run_job catches an Exception, never a SystemExit) and the sweep ends FAILED
    naming this job (trajsynth.tracking.sweep); Hydra prints the message without a traceback."""


def fail(message: str) -> None:
    """One ``error:`` line and exit status 2; in a job of a sweep, a :class:`SweepJobError`."""
    if sweep_job() is not None:
        log.error(f"error: {message}")  # into the job's own log (a SLURM job's .submitit/<id>/)
        raise SweepJobError(message)
    print(f"error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(2)


def checkpoint_dir(c: Config, data_hash: str) -> Path:
    """Where a stage keeps its checkpoints: outside DVC outputs (DVC deletes those before a
    run), keyed by the config and inputs so a changed stage never resumes a stale run."""
    return Path(c.paths.logs) / "checkpoints" / f"{c.stage}-{config_hash(c, data_hash)}"


def run_name(stage: str) -> str:
    """The stage's name; for a job of a sweep, the job's overrides (``dropout=0.2``), which tell the
    children of one parent run apart in the UI."""
    job = sweep_job()
    if job is not None and job.override_dirname:
        return job.override_dirname
    return stage


def _task_overrides() -> list[str]:
    """The command line's overrides of this run (``experiment=real_data``, a sweep job's ``dropout=0.2``)."""
    job = hydra_job()
    return list(job.overrides) if job is not None else []


def _sweep_parent() -> tuple[str | None, str | None]:
    """(parent run id, sweep name) when this job is part of a Hydra multirun."""
    job = sweep_job()
    if job is None:
        return None, None
    marker = job.sweep_dir / "parent_run_id"
    parent = marker.read_text().strip() if marker.exists() else None
    return parent, job.sweep_dir.name


def output_dirs(c: Config) -> tuple[Path, Path]:
    """(models, reports) folders a stage writes: ``paths.models`` and ``paths.reports`` for a
    single run; for a job of a Hydra multirun, folders in its own job directory, so parallel
    jobs never overwrite each other's (or the pipeline's) files."""
    job = sweep_job()
    if job is not None:
        return job.output_dir / "models", job.output_dir / "reports"
    return Path(c.paths.models), Path(c.paths.reports)


def run_by_dvc() -> bool:
    """DVC runs a stage (``dvc repro``, ``dvc exp run``) with ``DVC_STAGE`` set: its outputs are the
    pipeline's."""
    return bool(os.environ.get("DVC_STAGE"))


def run_folder(cfg: DictConfig) -> Path | None:
    """Where this run writes instead of the pipeline's folders, or None where it writes those.

    A run DVC makes (:func:`run_by_dvc`) writes the pipeline's outputs. Any other run of a pipeline
    stage (``python src/train_decoder.py dropout=0.1``, a sweep's job) is ad hoc and writes under a
    folder of its own, as lightning-hydra-template's ``logs/train/runs/<time>``:
    ``logs/runs/<stage>/<time>``, or the sweep job's folder. So it never overwrites a DVC output
    (``dvc status`` stays clean). ``outputs=pipeline`` writes the pipeline's folders by hand
    (scripts that chain stages without DVC)."""
    if run_by_dvc() or cfg.get("outputs") == "pipeline":
        return None
    job = sweep_job()
    if job is not None:
        return job.output_dir
    base = Path(cfg.paths.logs) / "runs" / str(cfg.stage) / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    folder, n = base, 1
    while folder.exists():  # two runs in one second
        n += 1
        folder = base.with_name(f"{base.name}_{n}")
    return folder


def redirect_outputs(cfg: DictConfig, overrides: Sequence[str] = ()) -> Path | None:
    """Move an ad-hoc run's outputs to its :func:`run_folder` (``paths.*`` changed in ``cfg``) and
    copy there the stage's inputs that live under a moved folder (the report's metrics, package's
    models), so it reads what the pipeline made and writes only its own folder. Returns the
    folder, or None when the run writes the pipeline's folders."""
    found = stage_entry(str(cfg.stage), overrides, Path(cfg.paths.root))
    folder = run_folder(cfg) if found is not None else None
    if folder is None:
        return None
    paths = {k: str(cfg.paths[k]) for k in ("root", *OUTPUT_KEYS)}
    given = {o.lstrip("+").split("=", 1)[0].removeprefix("paths.") for o in overrides}
    moved, copies = run_folder_paths(paths, found[1], folder, fixed=given)  # a folder the command line names wins
    for key, value in moved.items():
        cfg.paths[key] = value
    root = Path(paths["root"])
    for rel in copies:
        src, dst = root / rel, folder / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)
    folder.mkdir(parents=True, exist_ok=True)
    log.info(f"[{cfg.stage}] not run by DVC: outputs in {folder} (the pipeline's are left as DVC made them)")
    return folder


# Set while a stage script's main runs under :func:`skips_finished_jobs`: run_stage may then end
# a sweep job before its body, for the decorator to return the value its earlier run found.
_TAKES_OVER_FINISHED: ContextVar[bool] = ContextVar("takes_over_finished_jobs", default=False)


class FinishedBefore(Exception):
    """This sweep job finished before (trajsynth.tracking.finished_jobs): its run was taken over."""

    def __init__(self, objective: float | None):
        super().__init__("finished before")
        self.objective = objective


class skips_finished_jobs:  # noqa: N801 - a decorator, named as one
    """Decorate a stage script's ``main`` (under ``@hydra.main``) so that a resubmitted sweep runs only
    the jobs it lacks: a job of a sweep that finished before, at this commit, with this config and
    these inputs, its outputs intact, is taken over (its outputs copied into the new job's folder,
    its run made a child of the new sweep) and returns its objective without running again.
    ``rerun_finished=true`` runs it anyway.

    A class, not a closure: a cluster launcher pickles the task function, and an instance of an
    importable class travels by reference (a closure would carry this module's globals with it)."""

    def __init__(self, main: Callable[[DictConfig], float | None]):
        self.main = main
        functools.update_wrapper(self, main)  # Hydra finds the script's config folder through __wrapped__

    def __call__(self, cfg: DictConfig) -> float | None:
        token = _TAKES_OVER_FINISHED.set(True)
        try:
            return self.main(cfg)
        except FinishedBefore as done:
            return done.objective
        finally:
            _TAKES_OVER_FINISHED.reset(token)


@contextmanager
def run_stage(
    cfg: DictConfig,
    *,
    inputs: Sequence[str | Path] = (),
    resumable: bool = False,
    use_torch: bool = False,
    preflight: Callable[[Config], None] | None = None,
    objective: str | None = None,
) -> Iterator[tuple[Config, StageRunContext]]:
    """Validate ``cfg`` (and run ``preflight``, the stage's own cheap input checks), pin
    threads, seed, and open the stage's MLflow run around the body. ``objective``: the metric a
    sweeper minimises (a validation metric, never a test one; None where a stage has none); the
    run is tagged with it, and the sweep's parent run takes the best child's params and value."""
    try:
        c = validate(cfg)  # unknown keys too: nothing is written before the config is right
        folder = redirect_outputs(cfg, _task_overrides())
        if folder is not None:
            c = validate(cfg)  # with the run folder's paths
        if preflight is not None:
            preflight(c)
        uri = resolve_uri(c.tracking.uri, c.paths.root)
        try:
            check_server(uri, c.tracking.connect_timeout_s)
        except TrajsynthError as e:
            if not c.tracking.fallback_local:
                raise
            uri = default_uri(c.paths.root)
            log.warning(f"{e}; recording locally in {uri}")
    except TrajsynthError as e:
        fail(str(e))
    set_threads(c.threads, use_torch)
    seed_everything(c.seed, use_torch)
    ctx = StageRunContext(c, cfg, uri, inputs, resumable, objective)
    ctx.folder = folder
    if _TAKES_OVER_FINISHED.get() and not c.rerun_finished and sweep_job() is not None:
        try:
            done = ctx.take_over_finished()
        except TrajsynthError as e:
            fail(str(e))
        if done is not None:
            raise done
    previous = on_sigterm()
    try:
        ctx.open()
        yield c, ctx
    except TrajsynthError as e:
        ctx.close("FAILED")
        fail(str(e))
    except Terminated:
        ctx.close("KILLED")
        if os.environ.get("SUBMITIT_EXECUTOR") and sweep_job() is not None:
            # a cluster job's SIGTERM (scancel, its time limit): the job still hands its result back,
            # so the sweep hears of it instead of waiting on a job that left nothing
            raise SweepJobError("stopped by SIGTERM (scancel, or the job's time limit): its run ended KILLED") from None
        raise SystemExit(128 + signal.SIGTERM) from None
    except KeyboardInterrupt:
        ctx.close("KILLED")
        raise
    except BaseException:
        ctx.close("FAILED")
        raise
    else:
        ctx.close("FINISHED")
    finally:
        restore_sigterm(previous)


class StageRunContext:
    """The stage's MLflow run plus the stage's bookkeeping (input hash, checkpoint folder)."""

    def __init__(
        self, c: Config, raw_cfg: DictConfig, uri: str, inputs: Sequence, resumable: bool, objective: str | None = None
    ):
        self.c = c
        self.objective_key = objective
        self.folder: Path | None = None  # an ad-hoc run's own folder (run_folder)
        self.children: dict[str, str] = {}  # child runs not finished yet: name -> run id
        self.logged: dict[str, dict[str, int]] = {}  # resumed children: run id -> last step of each metric
        self.raw_cfg = raw_cfg
        self.uri = uri
        self.inputs = [Path(p) for p in inputs]
        self.resumable = resumable
        self.data_hash = hash_inputs(self.inputs)
        self.checkpoints = checkpoint_dir(c, self.data_hash)
        self.run = None
        self.commit = "unknown"
        self.written_since = 0  # the outputs this run puts in place: WRITTEN[written_since:] (set by open)

    def take_over_finished(self) -> FinishedBefore | None:
        """Take over the run of this sweep job that finished before (trajsynth.tracking.finished_jobs)
        and return it, with its objective, for :func:`run_stage` to raise; None where the job must run."""
        from mlflow.entities import RunTag  # lazy: see open()

        client, _ = open_store(self.uri, self.c.tracking.experiment, Path(self.c.paths.root) / "mlartifacts")
        path = record_path(self.c.paths.logs, self.checkpoints.name)
        job, why = finished_job(path, client=client, tracking_uri=self.uri, git_commit=git_commit(self.c.paths.root))
        if job is None:
            if path.exists():
                log.info(f"[{self.c.stage}] this job ran before and is run again: {why}")
            return None
        parent, sweep = _sweep_parent()
        take_over(path, job, self.folder or Path(self.c.paths.root), sweep)
        tags = {"sweep": sweep, "first_sweep": client.get_run(job.run_id).data.tags.get("first_sweep", job.sweep)}
        if parent:
            tags["mlflow.parentRunId"] = parent
        client.log_batch(job.run_id, tags=[RunTag(k, v) for k, v in tags.items()])
        log.info(
            f"[{self.c.stage}] this job finished before, in sweep {job.sweep} at this commit with this config and "
            f"these inputs: its run {job.run_id} and outputs are taken over, not rerun (rerun_finished=true reruns it)"
        )
        return FinishedBefore(self.objective(client.get_run(job.run_id).data.metrics))

    def open(self) -> None:
        from .tracking.run import StageRun  # lazy, as MLflow: a config mistake must fail before they load

        forget_run(output_dirs(self.c)[1], self.c.stage)
        self.written_since = len(WRITTEN)
        client, exp_id = open_store(self.uri, self.c.tracking.experiment, Path(self.c.paths.root) / "mlartifacts")
        run_id_file = self.checkpoints / "mlflow_run_id"
        resume = run_id_file.read_text().strip() if self.resumable and run_id_file.exists() else None
        parent, sweep = _sweep_parent()
        commit = self.commit = git_commit(self.c.paths.root)
        host = socket.gethostname()
        # a run a SIGKILL left RUNNING is marked KILLED (SIGINT and SIGTERM mark their own)
        StageRun.mark_dead_runs_killed(client, exp_id, host, keep=resume)
        tags = {
            "stage": self.c.stage,
            "dvc_stage": self.c.stage,
            "git_commit": commit,
            "data_hash": self.data_hash,
            "data_source": self.c.data.source,
            "config_hash": self.checkpoints.name,
            "profile": self.c.profile_name,  # "none": the full sizes; else a quick look, not a result
            "host": host,  # with pid: a RUNNING run whose process is gone was killed
            "pid": str(os.getpid()),
            **mlflow_system_tags(self.c.paths.root, commit),
            **cluster_tags(),
        }
        if self.folder is not None:
            tags["run_folder"] = str(self.folder)  # an ad-hoc run: its outputs are there
        if self.objective_key:
            tags["objective"] = self.objective_key  # what the sweep parent ranks its children by
        if parent:
            tags["mlflow.parentRunId"] = parent
        if sweep:
            tags["sweep"] = sweep
        with sigterm_held():  # created and remembered at once: close() ends only a run it knows
            self.run = StageRun.start(client, exp_id, name=run_name(self.c.stage), tags=tags, resume_run_id=resume)
        if self.resumable:
            self.checkpoints.mkdir(parents=True, exist_ok=True)
            run_id_file.write_text(self.run.run_id + "\n")
        self.run.log_params(run_params(self.c, _task_overrides()))  # what DVC tracks, not every path
        if self.inputs and resume is None:
            self._log_input()
        self.run.log_text(OmegaConf.to_yaml(self.raw_cfg, resolve=True), "config/resolved.yaml")
        log.info(f"[{self.c.stage}] MLflow run {self.run.run_id} in {self.uri}")

    def _log_input(self) -> None:
        """The stage's inputs as an MLflow dataset (the UI's Datasets column): the data source and
        the input folders, with the hash of their bytes as its digest."""
        from mlflow.entities import Dataset, DatasetInput, InputTag  # lazy: see open()

        root = Path(self.c.paths.root)
        names = [str(p.relative_to(root)) if p.is_relative_to(root) else str(p) for p in self.inputs]
        dataset = Dataset(
            name=f"{self.c.data.source}: {', '.join(names)}",
            digest=self.data_hash[:16],
            source_type="local",
            source=json.dumps({"uris": [str(p) for p in self.inputs]}),
        )
        context = InputTag(key="mlflow.data.context", value=self.c.stage)
        self.run.client.log_inputs(self.run.run_id, datasets=[DatasetInput(dataset, tags=[context])])

    # thin delegates, so a stage script reads `run.log_metrics(...)`
    def log_metrics(self, metrics, step=None):
        self.run.log_metrics(metrics, step)

    def log_artifact(self, path, artifact_path=None):
        self.run.log_artifact(path, artifact_path)

    def set_tags(self, tags):
        self.run.set_tags(tags)

    def logger(self, run_id: str | None = None):
        """A picklable ``log(metrics, step)`` into this run (or its child ``run_id``), for worker processes."""
        from .tracking.run import MetricLogger  # lazy: see open()

        run_id = run_id or self.run.run_id
        logged = self.run.logged if run_id == self.run.run_id else self.logged.get(run_id)
        return MetricLogger(self.uri, run_id, logged)

    def child_run(self, name: str, tags: dict[str, str] | None = None) -> str:
        """A child of this stage's run (one per decoder variant, nested under it in the MLflow UI);
        returns its id. A resumed stage carries on in the children it had, logging no step they
        have already. It ends with the stage's run unless :meth:`finish_child` ends it first."""
        from .tracking.run import logged_steps  # lazy: see open()

        marker = self.checkpoints / f"child_run_{name}"
        run_id = marker.read_text().strip() if self.resumable and marker.exists() else None
        client = self.run.client
        if run_id is not None:
            try:
                logged = logged_steps(client, run_id)
                with sigterm_held():  # RUNNING again and known to close() at once
                    client.update_run(run_id, status="RUNNING")
                    self.children[name] = run_id
                self.logged[run_id] = logged
            except Exception:  # the store was reset: a new child
                run_id = None
        if run_id is None:
            own = {
                "mlflow.parentRunId": self.run.run_id,
                "parent_stage": self.c.stage,  # not `stage`: the stage's own runs stay one per run
                "host": socket.gethostname(),
                "pid": str(os.getpid()),
                **mlflow_system_tags(self.c.paths.root, self.commit),  # the UI's user, source and version
                **(tags or {}),
            }
            with sigterm_held():  # created and known to close() at once
                run_id = client.create_run(self.run.experiment_id, run_name=name, tags=own).info.run_id
                self.children[name] = run_id
            if self.resumable:
                self.checkpoints.mkdir(parents=True, exist_ok=True)
                marker.write_text(run_id + "\n")
        else:
            client.set_tag(run_id, "pid", str(os.getpid()))
        return run_id

    def finish_child(self, name: str, metrics: dict, params: dict) -> None:
        """Log a child's final ``metrics`` and ``params`` and end it FINISHED."""
        from .tracking.run import StageRun  # lazy: see open()

        run_id = self.children[name]
        child = StageRun(self.run.client, run_id, self.run.experiment_id, self.logged.get(run_id))
        child.log_params(params)
        child.log_metrics(metrics)
        with sigterm_held():  # ended and forgotten at once: close() never ends it a second time
            child.finish("FINISHED")
            self.children.pop(name)

    def objective(self, metrics: dict) -> float | None:
        """The stage's return value: its objective's value in ``metrics`` (NaN when it is missing),
        None for a stage that has no objective."""
        if self.objective_key is None:
            return None
        return float(metrics.get(self.objective_key, float("nan")))

    @property
    def run_id(self) -> str:
        return self.run.run_id

    def close(self, status: str) -> None:
        """End the children left open and the run with ``status``; a SIGTERM meanwhile is dropped
        (the run is ending anyway), so it never leaves them half closed."""
        with sigterm_held(replay=False):
            self._close(status)

    def _close(self, status: str) -> None:
        if self.run is None:
            return
        try:
            for run_id in self.children.values():  # children the stage did not finish end as it does
                self.run.client.set_terminated(run_id, status=status)
            # what the run computed with, read now that the stage has loaded what it uses
            self.run.set_tags(numerics_tags())
            self.run.finish(status)
            if status == "FINISHED":
                # beside the outputs this run wrote: the report cites this run for them
                record_run(
                    output_dirs(self.c)[1],
                    stage=self.c.stage,
                    run_id=self.run.run_id,
                    experiment=self.c.tracking.experiment,
                    git_commit=self.commit,
                    data_source=self.c.data.source,
                    written_since=self.written_since,
                )
        finally:
            if status == "FINISHED" and self.resumable:
                shutil.rmtree(self.checkpoints, ignore_errors=True)
        job = sweep_job()
        if status == "FINISHED" and job is not None and _TAKES_OVER_FINISHED.get():
            # after the checkpoints went: what the job leaves, for a resubmitted sweep to take over
            # (a stage script under skips_finished_jobs; rerun_finished=true too, for the next one)
            record_finished(
                record_path(self.c.paths.logs, self.checkpoints.name),
                stage=self.c.stage,
                run_id=self.run.run_id,
                tracking_uri=self.uri,
                git_commit=self.commit,
                sweep=job.sweep_dir.name,
                base=self.folder or Path(self.c.paths.root),
                since=self.written_since,
            )
