"""Experiment tracking with MLflow: the store, stage runs, sweeps."""
