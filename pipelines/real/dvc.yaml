# Written by `python -m trajsynth.config.dvc_yaml` from pipelines/stages.yaml: edit that file, not this one.
# The real Robobarista export (data=dme_npy, ../shared/data/robobarista-dme) as a pipeline of its
# own, with its own dvc.lock beside this file:   dvc repro pipelines/real/dvc.yaml
# Every stage is the synthetic pipeline's script with experiment=real_data (data/real,
# models/real, reports/real), plus the cross-validated evaluation (crossval, headline); tsne and
# the ablations are the synthetic pipeline's only. Commands run from the repository root (wdir);
# params come from pipelines/real/params.yaml, this pipeline's own (the synthetic pipeline's
# params.yaml never reaches it). reports/real/summary.json is the only metrics file and each
# stage records its MLflow run in reports/real/runs/<stage>.json.
stages:

  download:
    desc: The raw data of the pipeline's source under data/real/raw.
    wdir: ../..
    cmd: python src/download.py experiment=real_data
    deps:
    - src/download.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/download.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/io.py
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    params:
    - pipelines/real/params.yaml:
      - defaults
      - seed
      - data
    outs:
    - data/real/raw
    - reports/real/runs/download.json:
        cache: false

  preprocess:
    desc: Grids, bags of words, resampled trajectories and the split, in data/real/processed.
    wdir: ../..
    cmd: python src/preprocess.py experiment=real_data
    deps:
    - data/real/raw
    - src/preprocess.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/preprocess.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/io.py
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    params:
    - pipelines/real/params.yaml:
      - defaults
      - seed
      - data.strict
      - data.test_fraction
      - data.max_file_bytes
      - preprocess
    outs:
    - data/real/processed
    - reports/real/metrics/data_card.json:
        cache: false
    - reports/real/runs/preprocess.json:
        cache: false

  dtw_matrix:
    desc: 'DTW-MT between every two demonstrations: the encoder''s loss, every expert lookup.'
    wdir: ../..
    cmd: python src/dtw_matrix.py experiment=real_data
    deps:
    - data/real/processed
    - src/dtw_matrix.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/dtw_matrix.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - defaults
      - seed
      - threads
    outs:
    - data/real/dtw
    - reports/real/runs/dtw_matrix.json:
        cache: false

  train_encoder:
    desc: The Deep Multimodal Embedding (thesis chapter 4) and its retrieval baselines.
    wdir: ../..
    cmd: python src/train_encoder.py experiment=real_data
    deps:
    - data/real/processed
    - data/real/dtw
    - src/train_encoder.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - conf/train_encoder.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/training
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - defaults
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
    - reports/real/plots/encoder_curves.json:
        cache: false

  export_contexts:
    desc: 'The encoder''s context vectors of every pair and demonstration: the decoder''s input.'
    wdir: ../..
    cmd: python src/export_contexts.py experiment=real_data
    deps:
    - data/real/processed
    - data/real/dtw
    - models/real/encoder
    - src/export_contexts.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/export_contexts.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/training
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - defaults
      - seed
    outs:
    - data/real/contexts
    - reports/real/runs/export_contexts.json:
        cache: false

  train_decoder:
    desc: One RNN-MDN per context variant (thesis chapter 5), then Tables 5-1 to 5-5 and their figures.
    wdir: ../..
    cmd: python src/train_decoder.py experiment=real_data
    deps:
    - data/real/processed
    - data/real/contexts
    - src/train_decoder.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - conf/train_decoder.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/training
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - defaults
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
    - reports/real/plots/decoder_curves.json:
        cache: false

  crossval:
    desc: 'The cross-validated evaluation, one job per fold: every method on the fold''s test pairs.'
    wdir: ../..
    cmd: python src/crossval.py experiment=real_data
    deps:
    - data/real/processed
    - data/real/dtw
    - src/crossval.py
    - conf/config.yaml
    - conf/crossval.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hparams_search/crossval.yaml
    - conf/hydra/default.yaml
    - conf/hydra/launcher/cores.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/training
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - defaults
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
    desc: The table over all folds, its verdict and figure.
    wdir: ../..
    cmd: python src/headline.py experiment=real_data
    deps:
    - reports/real/crossval
    - src/headline.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/headline.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/report
    - src/trajsynth/runtime.py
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
    - reports/real/pair_scores.parquet:
        cache: false
    - reports/real/folds.csv:
        cache: false
    - reports/real/figures/headline.png:
        cache: false
    - reports/real/metrics/headline.json:
        cache: false
    - reports/real/runs/headline.json:
        cache: false

  report:
    desc: 'The report, Markdown and HTML: every stage''s numbers beside the thesis''s, citing each stage''s run.'
    wdir: ../..
    cmd: python src/report.py experiment=real_data
    deps:
    - reports/real/runs/download.json
    - reports/real/runs/preprocess.json
    - reports/real/runs/dtw_matrix.json
    - reports/real/runs/train_encoder.json
    - reports/real/runs/export_contexts.json
    - reports/real/runs/train_decoder.json
    - reports/real/metrics/data_card.json
    - reports/real/metrics/encoder.json
    - reports/real/metrics/decoder.json
    - reports/real/plots/decoder_curves.json
    - reports/real/figures/encoder
    - reports/real/figures/decoder
    - reports/real/tables/decoder
    - reports/real/runs/crossval.json
    - reports/real/runs/headline.json
    - reports/real/crossval
    - reports/real/headline.csv
    - reports/real/validation.csv
    - reports/real/target.json
    - reports/real/figures/headline.png
    - src/report.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/report.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/evaluation
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/report
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - profile_name
    outs:
    - reports/real/report.md:
        cache: false
    - reports/real/report.html:
        cache: false
    - reports/real/figures/report:
        cache: false
    - reports/real/runs/report.json:
        cache: false
    metrics:
    - reports/real/summary.json:
        cache: false

  train_flow:
    desc: 'The deployed generator: the flow the cross-validation scores, trained on the training split.'
    wdir: ../..
    cmd: python src/train_flow.py experiment=real_data
    deps:
    - data/real/processed
    - src/train_flow.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - conf/train_flow.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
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

  package:
    desc: 'The model people use: bundle, model card and an MLflow pyfunc model, registered as `trajsynth`.'
    wdir: ../..
    cmd: python src/package.py experiment=real_data
    deps:
    - data/real/processed
    - data/real/raw
    - models/real/encoder
    - models/real/decoder
    - models/real/flow
    - reports/real/headline.csv
    - src/package.py
    - conf/config.yaml
    - conf/data/dme_npy.yaml
    - conf/experiment/real_data.yaml
    - conf/hydra/default.yaml
    - conf/package.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/generation
    - src/trajsynth/inference
    - src/trajsynth/io.py
    - src/trajsynth/metrics
    - src/trajsynth/models
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/progress.py
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/workflows
    params:
    - pipelines/real/params.yaml:
      - seed
      - profile_name
      - package
      - evaluate.pool_pairs
      - evaluate.pool_temperature
      - evaluate.decodings
      - evaluate.flow.mbr_candidates
      - evaluate.flow.rmbr_candidates
      - preprocess.grid_cells
      - preprocess.voxel_sizes
    outs:
    - models/real/bundle
    - reports/real/model_card.md:
        cache: false
    - reports/real/registered_model.json:
        cache: false
    - reports/real/figures/deployed.png:
        cache: false
    - reports/real/runs/package.json:
        cache: false
