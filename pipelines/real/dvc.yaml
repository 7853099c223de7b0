# The real Robobarista export (data=dme_npy, ../shared/data/robobarista-dme) as a pipeline of
# its own, with its own dvc.lock beside this file:   dvc repro pipelines/real/dvc.yaml
# Every stage is the synthetic pipeline's script with experiment=real_data (data/real,
# models/real, reports/real), plus the cross-validated evaluation (crossval, headline).
# Commands run from the repository root (wdir); params come from pipelines/real/params.yaml,
# this pipeline's own (the synthetic pipeline's params.yaml never reaches it). As in the
# synthetic pipeline, reports/real/summary.json is the only metrics file and each stage records
# its MLflow run in reports/real/runs/<stage>.json.
stages:
  download:
    wdir: ../..
    cmd: python src/download.py experiment=real_data
    deps:
      - src/download.py
      - conf/download.yaml
      - conf/data/dme_npy.yaml  # the export's location, pinned commit and checksums
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/io.py
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
    params:
      - pipelines/real/params.yaml:
          - seed
    outs:
      - data/real/raw
      - reports/real/runs/download.json:
          cache: false

  preprocess:
    wdir: ../..
    cmd: python src/preprocess.py experiment=real_data
    deps:
      - data/real/raw
      - src/preprocess.py
      - conf/preprocess.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/io.py
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
    params:
      - pipelines/real/params.yaml:
          - seed
          - data.test_fraction
          - preprocess
    outs:
      - data/real/processed
      - reports/real/metrics/data_card.json:
          cache: false
      - reports/real/runs/preprocess.json:
          cache: false

  dtw_matrix:  # DTW-MT between every two demonstrations: the encoder's loss, every expert lookup
    wdir: ../..
    cmd: python src/dtw_matrix.py experiment=real_data
    deps:
      - data/real/processed
      - src/dtw_matrix.py
      - conf/dtw_matrix.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - threads
    outs:
      - data/real/dtw
      - reports/real/runs/dtw_matrix.json:
          cache: false

  train_encoder:
    wdir: ../..
    cmd: python src/train_encoder.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/dtw
      - src/train_encoder.py
      - conf/train_encoder.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/plots
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - threads
          - device
          - train_encoder
          - encoder
    outs:
      - models/real/encoder
      - reports/real/figures/encoder
      - reports/real/metrics/encoder.json:
          cache: false
      - reports/real/runs/train_encoder.json:
          cache: false

  export_contexts:
    wdir: ../..
    cmd: python src/export_contexts.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/dtw
      - models/real/encoder
      - src/export_contexts.py
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/plots
      - src/trajsynth/progress.py
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
    outs:
      - data/real/contexts
      - reports/real/runs/export_contexts.json:
          cache: false

  train_decoder:
    wdir: ../..
    cmd: python src/train_decoder.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/contexts
      - src/train_decoder.py
      - conf/train_decoder.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/plots
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - threads
          - device
          - train_decoder
          - decoder
          - alpha
          - beta
          - gamma
          - dropout
          - n_mix_trans
          - n_mix_rot
          - context
          - evaluate.groups
    outs:
      - models/real/decoder
      - reports/real/figures/decoder
      - reports/real/tables/decoder:
          cache: false
      - reports/real/metrics/decoder.json:
          cache: false
      - reports/real/runs/train_decoder.json:
          cache: false

  crossval:
    wdir: ../..
    cmd: python src/crossval.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/dtw
      - src/crossval.py
      - conf/crossval.yaml
      - conf/hparams_search/crossval.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/plots
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - device
          - evaluate
          - train_encoder
          - train_decoder
          - encoder
          - decoder
          - alpha
          - beta
          - gamma
          - dropout
          - n_mix_trans
          - n_mix_rot
    outs:
      - reports/real/crossval
      - reports/real/runs/crossval.json:
          cache: false

  headline:
    wdir: ../..
    cmd: python src/headline.py experiment=real_data
    deps:
      - reports/real/crossval
      - src/headline.py
      - conf/headline.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/plots
      - src/trajsynth/report
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - evaluate.n_folds
          - evaluate.bootstrap_resamples
          - evaluate.models
    outs:
      - reports/real/headline.csv:
          cache: false
      - reports/real/validation.csv:
          cache: false
      - reports/real/target.json:
          cache: false
      - reports/real/figures/headline.png:
          cache: false
      - reports/real/metrics/headline.json:
          cache: false
      - reports/real/runs/headline.json:
          cache: false

  report:
    wdir: ../..
    cmd: python src/report.py experiment=real_data
    deps:
      - reports/real/runs/download.json  # the runs the report cites
      - reports/real/runs/preprocess.json
      - reports/real/runs/dtw_matrix.json
      - reports/real/runs/train_encoder.json
      - reports/real/runs/export_contexts.json
      - reports/real/runs/train_decoder.json
      - reports/real/runs/crossval.json
      - reports/real/runs/headline.json
      - reports/real/metrics/data_card.json
      - reports/real/metrics/encoder.json
      - reports/real/metrics/decoder.json
      - reports/real/tables/decoder
      - reports/real/headline.csv
      - reports/real/validation.csv
      - reports/real/target.json
      - src/report.py
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/plots
      - src/trajsynth/progress.py
      - src/trajsynth/report
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - profile_name  # a profile's run is labelled as one
    outs:
      - reports/real/report.md:
          cache: false
      - reports/real/report.html:
          cache: false
      - reports/real/figures/report:
          cache: false
      - reports/real/runs/report.json:
          cache: false
    metrics:  # the only one: the pipeline's headline numbers, what `dvc exp show` shows
      - reports/real/summary.json:
          cache: false

  train_flow:  # the deployed generator: the flow the cross-validation scores, trained on the training split
    wdir: ../..
    cmd: python src/train_flow.py experiment=real_data
    deps:
      - data/real/processed
      - src/train_flow.py
      - conf/train_flow.yaml
      - conf/experiment/real_data.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/plots
      - src/trajsynth/progress.py
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - threads
          - device
          - evaluate.flow
    outs:
      - models/real/flow
      - reports/real/runs/train_flow.json:
          cache: false

  package:  # the model people use: bundle + model card + an MLflow pyfunc model, registered as `trajsynth`
    wdir: ../..
    cmd: python src/package.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/raw  # the input example: a test pair's point cloud
      - models/real/encoder
      - models/real/decoder
      - models/real/flow
      - reports/real/headline.csv  # the model card's scores (cross-validated)
      - conf/experiment/real_data.yaml
      - src/package.py
      - conf/package.yaml
      - src/trajsynth/__init__.py
      - src/trajsynth/config
      - src/trajsynth/data
      - src/trajsynth/device.py
      - src/trajsynth/errors.py
      - src/trajsynth/evaluation
      - src/trajsynth/generation
      - src/trajsynth/io.py
      - src/trajsynth/metrics
      - src/trajsynth/models
      - src/trajsynth/paths.py
      - src/trajsynth/progress.py
      - src/trajsynth/plots
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - pipelines/real/params.yaml:
          - seed
          - profile_name  # a profile's run says so in the model card and the registry
          - package
          - evaluate.pool_pairs
          - evaluate.pool_temperature
          - evaluate.decodings
          - evaluate.flow.mbr_candidates  # which headline row the card names
          - evaluate.flow.rmbr_candidates
          - preprocess.grid_cells
          - preprocess.voxel_sizes
    outs:
      - models/real/bundle
      - reports/real/model_card.md:
          cache: false
      - reports/real/registered_model.json:
          cache: false
      - reports/real/figures/deployed.png:  # the deployed model's answers beside expert and retrieval, over the part
          cache: false
      - reports/real/runs/package.json:
          cache: false
