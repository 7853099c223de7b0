"""Using a trained model: bundle it, generate trajectories for a new point cloud and instruction,
log and serve it as an MLflow model (``bundle`` -> ``query`` -> ``generate`` -> ``export`` /
``views``; ``pyfunc`` and ``card`` for MLflow)."""
