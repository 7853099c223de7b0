# @package _global_
# The folds of the cross-validated evaluation as one Hydra sweep: one job per fold.
# One job per fold 0 .. evaluate.n_folds - 1 (the params file's value); the headline stage refuses a
# missing fold, and a job refuses a fold >= n_folds.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      evaluate.fold: range(0,${evaluate.n_folds})
