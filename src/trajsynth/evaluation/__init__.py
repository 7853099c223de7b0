"""The evaluation harness: floors, ceilings and the two protocols (methods), the thesis's
tables (synthesis, baselines), the cross-validated folds (crossval), scoring and intervals
(scoring, statistics) and the headline table over the folds (headline). How a model answers a
pair lives in :mod:`trajsynth.inference`; the metric itself in :mod:`trajsynth.metrics`.
"""
