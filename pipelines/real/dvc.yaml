# The real Robobarista export (data=dme_npy, ../shared/data/robobarista-dme) as a pipeline of
# its own, with its own dvc.lock beside this file:   dvc repro pipelines/real/dvc.yaml
# Every stage is the synthetic pipeline's script with experiment=real_data (data/real,
# models/real, reports/real), plus the cross-validated evaluation (crossval, headline).
# Commands run from the repository root (wdir); params come from its params.yaml.
stages:
  download:
    wdir: ../..
    cmd: python src/download.py experiment=real_data
    deps:
      - src/download.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/dme_npy.py
      - src/trajsynth/data/download.py
      - conf/download.yaml
      - conf/data/dme_npy.yaml  # the export's location, pinned commit and checksums
      - conf/experiment/real_data.yaml
    params:
      - seed
    outs:
      - data/real/raw

  preprocess:
    wdir: ../..
    cmd: python src/preprocess.py experiment=real_data
    deps:
      - data/real/raw
      - src/preprocess.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/dme_npy.py
      - src/trajsynth/data/preprocess.py
      - src/trajsynth/data/difficulty.py
      - src/trajsynth/data/resample.py
      - src/trajsynth/data/offsets.py
      - src/trajsynth/data/splits.py
      - src/trajsynth/data/processed.py
      - conf/preprocess.yaml
      - conf/experiment/real_data.yaml
    params:
      - seed
      - data.test_fraction
      - preprocess
    outs:
      - data/real/processed
    metrics:
      - reports/real/metrics/data_card.json:
          cache: false

  train_encoder:
    wdir: ../..
    cmd: python src/train_encoder.py experiment=real_data
    deps:
      - data/real/processed
      - src/train_encoder.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/models
      - src/trajsynth/training
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/stage.py
      - conf/train_encoder.yaml
      - conf/encoder
      - conf/experiment/real_data.yaml
    params:
      - seed
      - threads
      - device
      - train_encoder
    outs:
      - models/real/encoder
      - data/real/dtw:
          persist: true
      - reports/real/figures/encoder
    metrics:
      - reports/real/metrics/encoder.json:
          cache: false

  export_contexts:
    wdir: ../..
    cmd: python src/export_contexts.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/dtw
      - models/real/encoder
      - src/export_contexts.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/data/contexts.py
      - src/trajsynth/models
      - conf/experiment/real_data.yaml
    params:
      - seed
    outs:
      - data/real/contexts

  train_decoder:
    wdir: ../..
    cmd: python src/train_decoder.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/contexts
      - src/train_decoder.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/decoder.py
      - src/trajsynth/models
      - src/trajsynth/training
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/plots
      - src/trajsynth/stage.py
      - conf/train_decoder.yaml
      - conf/decoder
      - conf/experiment/real_data.yaml
    params:
      - seed
      - threads
      - device
      - train_decoder
      - alpha
      - beta
      - gamma
      - dropout
      - n_mix_trans
      - n_mix_rot
      - context
    outs:
      - models/real/decoder
      - reports/real/figures/decoder
      - reports/real/tables/decoder:
          cache: false
    metrics:
      - reports/real/metrics/decoder.json:
          cache: false

  crossval:
    wdir: ../..
    cmd: python src/crossval.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/dtw
      - src/crossval.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/crossval.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/data/groups.py
      - src/trajsynth/data/preprocess.py
      - src/trajsynth/data/offsets.py
      - src/trajsynth/models
      - src/trajsynth/training
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/tracking
      - src/trajsynth/stage.py
      - conf/crossval.yaml
      - conf/hparams_search/crossval.yaml
      - conf/encoder
      - conf/decoder
      - conf/experiment/real_data.yaml
    params:
      - seed
      - device
      - evaluate
      - train_encoder
      - train_decoder
      - alpha
      - beta
      - gamma
      - dropout
      - n_mix_trans
      - n_mix_rot
    outs:
      - reports/real/crossval

  headline:
    wdir: ../..
    cmd: python src/headline.py experiment=real_data
    deps:
      - reports/real/crossval
      - src/headline.py
      - src/trajsynth/workflows/crossval.py
      - src/trajsynth/evaluation
      - src/trajsynth/plots
      - src/trajsynth/report/build.py  # the verdict's wording
      - conf/headline.yaml
    params:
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
    metrics:
      - reports/real/metrics/headline.json:
          cache: false

  report:
    wdir: ../..
    cmd: python src/report.py experiment=real_data
    deps:
      - reports/real/metrics/data_card.json
      - reports/real/metrics/encoder.json
      - reports/real/metrics/decoder.json
      - reports/real/tables/decoder
      - reports/real/headline.csv
      - reports/real/validation.csv
      - reports/real/target.json
      - src/report.py
      - src/trajsynth/workflows/report.py
      - src/trajsynth/report
    outs:
      - reports/real/report.md:
          cache: false
      - reports/real/report.html:
          cache: false
      - reports/real/figures/report:
          cache: false

  package:  # the model people use: bundle + model card + an MLflow pyfunc model, registered as `trajsynth`
    wdir: ../..
    cmd: python src/package.py experiment=real_data
    deps:
      - data/real/processed
      - data/real/raw  # the input example: a test pair's point cloud
      - models/real/encoder
      - models/real/decoder
      - reports/real/headline.csv  # the model card's scores (cross-validated)
      - conf/experiment/real_data.yaml
      - src/package.py
      - src/trajsynth/generation
      - src/trajsynth/workflows/package.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/workflows/decoder.py
      - src/trajsynth/models
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/data/features.py
      - src/trajsynth/data/raw_reader.py
      - src/trajsynth/data/raw_writer.py
      - src/trajsynth/stage.py
      - conf/package.yaml
    params:
      - seed
      - package
      - evaluate.pool_pairs
      - evaluate.pool_temperature
      - evaluate.decodings
      - preprocess.grid_cells
      - preprocess.voxel_sizes
    outs:
      - models/real/bundle
      - reports/real/model_card.md:
          cache: false
      - reports/real/registered_model.json:
          cache: false
