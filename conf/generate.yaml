# Primary config of `python src/generate.py` (also the console script `trajsynth-generate`):
#   trajsynth-generate generate.point_cloud=<csv> "generate.instruction='push the button'"
# Every key of generate: is in trajsynth.config.schema.GenerateConfig.
defaults:
  - config
  - _self_

stage: generate
generate:
  model: default            # default: paths.bundle (the pipeline's); a bundle folder; models:/trajsynth/<v>; runs:/<id>/model
  grid_row: 0
  bow_row: 0
  n_samples: 5
  out: generated
  figures: true
