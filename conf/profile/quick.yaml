# @package _global_
# The quick profile: every stage tiny, the whole pipeline in a few minutes.
# Select it in params.yaml (`- profile: quick`) or ad hoc: python src/<stage>.py profile=quick
profile_name: quick   # labels the report, model card and registry tags as a quick-profile run
data:
  synthetic:
    n_objects: 24
    n_parts: 30
    n_instructions: 30
    n_demos: 160
    n_users: 12
    points_per_part: 200
train_encoder:
  iterations: 400
  eval_every: 100
  checkpoint_every: 200
train_decoder:
  epochs: 4
  n_hallucinated: 20
ablations:
  epochs: 3
  n_samples: 2
