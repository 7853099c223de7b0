"""Experiment tracking with MLflow: the store, stage runs, sweeps, and provenance (what a run was
made from, which run made a stage's outputs)."""
