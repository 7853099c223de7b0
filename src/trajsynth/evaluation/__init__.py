"""Evaluation on the test split: the retrieval baselines of thesis Section 5-5-3 (baselines.py).

Scores are DTW-MT to each test pair's expert demonstration and accuracy, the share below
a threshold; the metric itself lives in :mod:`trajsynth.metrics`.
"""
