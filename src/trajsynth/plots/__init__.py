"""Figures (matplotlib, Agg backend): trajectories in 3-D, curves, the t-SNE map."""

import matplotlib

matplotlib.use("Agg")  # files only: the pipeline runs without a display
