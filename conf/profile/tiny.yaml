# @package _global_
# The test suite's profile: every stage in seconds (tests/conftest.py selects it).
profile_name: tiny   # labels the report, model card and registry tags as a tiny-profile run
data:
  synthetic:
    n_objects: 10
    n_parts: 12
    n_instructions: 12
    n_demos: 48
    n_users: 6
    points_per_part: 120
train_encoder:
  iterations: 60
  batch_size: 32
  eval_every: 20
  checkpoint_every: 20
train_decoder:
  epochs: 2
  batch_size: 8
  n_hallucinated: 4
decoder:
  hidden_size: 32
threads: 1
ablations:
  epochs: 1
  n_samples: 2
evaluate:
  n_folds: 2
  encoder_iterations: 60
  max_epochs: 2
  patience: 1
  bias_grid: [0.0]
  n_samples: 2
  k: 2
  chance_draws: 2
  pool_pairs: 2
  pool_pairs_grid: [2]
  pool_temperature_grid: [0.035, 0.07]
  control_candidates: 3
  decodings:
    - {name: mbr, start: nn, selection: self, n_candidates: 3}
    - {name: rstart_rmbr, start: pool, selection: pool, n_candidates: 3}
  guided: true
  flow: {iterations: 20, batch_size: 16, hidden: 32, blocks: 1, feature_dim: 4, noise_grid: [0.5, 1.0], mbr_candidates: 3, rmbr_candidates: 3, sample_steps: 4}
  bootstrap_resamples: 200
