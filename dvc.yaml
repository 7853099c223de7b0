# Written by `python -m trajsynth.config.dvc_yaml` from pipelines/stages.yaml: edit that file, not this one.
# The synthetic pipeline (`dvc repro`). Every stage runs one Hydra script; its values come from
# params.yaml (through conf/params/synthetic.yaml), so `params:` lists exactly the keys each stage
# reads and `dvc repro` reruns the stages whose params or deps changed. The one metrics file is
# reports/summary.json (the report stage's dozen headline numbers, so `dvc exp show` fits a
# screen); each stage's full numbers (reports/metrics/, the tables) are plain outputs. Each stage
# also writes reports/runs/<stage>.json, the MLflow run behind its outputs, which the report
# cites. Nothing is `persist`: every stage can be restored from DVC's run-cache.
plots:
- encoder_loss:
    template: linear
    title: 'Encoder: loss per training step, training and test pairs'
    x_label: training step
    y_label: loss
    x: step
    y:
      reports/plots/encoder_curves.json:
      - train/loss
      - test/loss
- encoder_constraints:
    template: linear
    title: 'Encoder: share of its ranking constraints satisfied'
    x_label: training step
    y_label: share satisfied
    x: step
    y:
      reports/plots/encoder_curves.json:
      - train/constraints_satisfied
      - test/constraints_satisfied
- decoder_loss:
    template: linear
    title: 'Decoder (main variant): losses per epoch'
    x_label: epoch
    y_label: negative log-likelihood
    x: step
    y:
      reports/plots/decoder_curves.json:
      - train/loss
      - val/loss
      - test/loss
      - train/nll_trans
      - train/nll_rot
      - train/nll_gripper
- decoder_dtw_mt:
    template: linear
    title: 'Decoder (main variant): teacher-forced DTW-MT per epoch'
    x_label: epoch
    y_label: DTW-MT (lower is better)
    x: step
    y:
      reports/plots/decoder_curves.json:
      - train/dtw_mt_tf
      - test/dtw_mt_tf
- tsne:
    template: scatter
    title: t-SNE map of the encoder's embedding of the pairs
    x_label: t-SNE 1
    y_label: t-SNE 2
    x: x
    y:
      reports/plots/tsne.json: y
stages:

  download:
    desc: The raw data of the pipeline's source under data/raw.
    cmd: python src/download.py
    deps:
    - src/download.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
    - conf/download.yaml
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
    - defaults
    - seed
    - data
    outs:
    - data/raw
    - reports/runs/download.json:
        cache: false

  preprocess:
    desc: Grids, bags of words, resampled trajectories and the split, in data/processed.
    cmd: python src/preprocess.py
    deps:
    - data/raw
    - src/preprocess.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - defaults
    - seed
    - data.strict
    - data.test_fraction
    - data.max_file_bytes
    - preprocess
    outs:
    - data/processed
    - reports/metrics/data_card.json:
        cache: false
    - reports/runs/preprocess.json:
        cache: false

  dtw_matrix:
    desc: 'DTW-MT between every two demonstrations: the encoder''s loss, every expert lookup.'
    cmd: python src/dtw_matrix.py
    deps:
    - data/processed
    - src/dtw_matrix.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
    - conf/dtw_matrix.yaml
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
    - defaults
    - seed
    - threads
    outs:
    - data/dtw
    - reports/runs/dtw_matrix.json:
        cache: false

  train_encoder:
    desc: The Deep Multimodal Embedding (thesis chapter 4) and its retrieval baselines.
    cmd: python src/train_encoder.py
    deps:
    - data/processed
    - data/dtw
    - src/train_encoder.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - defaults
    - seed
    - threads
    - device
    - train_encoder
    - encoder
    outs:
    - models/encoder
    - reports/figures/encoder
    - reports/metrics/encoder.json:
        cache: false
    - reports/runs/train_encoder.json:
        cache: false
    - reports/plots/encoder_curves.json:
        cache: false

  export_contexts:
    desc: 'The encoder''s context vectors of every pair and demonstration: the decoder''s input.'
    cmd: python src/export_contexts.py
    deps:
    - data/processed
    - data/dtw
    - models/encoder
    - src/export_contexts.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - defaults
    - seed
    outs:
    - data/contexts
    - reports/runs/export_contexts.json:
        cache: false

  tsne:
    desc: The t-SNE map of the pair embeddings (thesis Figure 5-16).
    cmd: python src/tsne.py
    deps:
    - data/processed
    - data/contexts
    - src/tsne.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
    - conf/hydra/default.yaml
    - conf/paths/default.yaml
    - conf/tracking/default.yaml
    - conf/tsne.yaml
    - src/trajsynth/__init__.py
    - src/trajsynth/config
    - src/trajsynth/data
    - src/trajsynth/errors.py
    - src/trajsynth/io.py
    - src/trajsynth/numerics.py
    - src/trajsynth/paths.py
    - src/trajsynth/plots
    - src/trajsynth/runtime.py
    - src/trajsynth/stage.py
    - src/trajsynth/tracking
    - src/trajsynth/workflows
    params:
    - defaults
    - seed
    outs:
    - reports/figures/tsne
    - reports/runs/tsne.json:
        cache: false
    - reports/plots/tsne.json:
        cache: false

  train_decoder:
    desc: One RNN-MDN per context variant (thesis chapter 5), then Tables 5-1 to 5-5 and their figures.
    cmd: python src/train_decoder.py
    deps:
    - data/processed
    - data/contexts
    - src/train_decoder.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - models/decoder
    - reports/figures/decoder
    - reports/tables/decoder:
        cache: false
    - reports/metrics/decoder.json:
        cache: false
    - reports/runs/train_decoder.json:
        cache: false
    - reports/plots/decoder_curves.json:
        cache: false

  ablations:
    desc: 'The thesis''s ablations as one Hydra sweep: one short decoder training per conf/ablation file.'
    cmd: python src/ablations.py
    deps:
    - data/processed
    - data/contexts
    - models/encoder
    - src/ablations.py
    - conf/ablation
    - conf/ablations.yaml
    - conf/config.yaml
    - conf/data/synthetic.yaml
    - conf/hparams_search/ablations.yaml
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
    - defaults
    - seed
    - device
    - ablations
    - evaluate.val_fraction
    - train_decoder
    - decoder
    - alpha
    - beta
    - gamma
    - dropout
    - n_mix_trans
    - n_mix_rot
    - context
    outs:
    - reports/ablations.csv:
        cache: false
    - reports/metrics/ablations.json:
        cache: false
    - reports/runs/ablations.json:
        cache: false

  report:
    desc: 'The report, Markdown and HTML: every stage''s numbers beside the thesis''s, citing each stage''s run.'
    cmd: python src/report.py
    deps:
    - reports/runs/download.json
    - reports/runs/preprocess.json
    - reports/runs/dtw_matrix.json
    - reports/runs/train_encoder.json
    - reports/runs/export_contexts.json
    - reports/runs/train_decoder.json
    - reports/metrics/data_card.json
    - reports/metrics/encoder.json
    - reports/metrics/decoder.json
    - reports/plots/decoder_curves.json
    - reports/figures/encoder
    - reports/figures/decoder
    - reports/tables/decoder
    - reports/runs/tsne.json
    - reports/runs/ablations.json
    - reports/figures/tsne
    - reports/ablations.csv
    - src/report.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - profile_name
    outs:
    - reports/report.md:
        cache: false
    - reports/report.html:
        cache: false
    - reports/figures/report:
        cache: false
    - reports/runs/report.json:
        cache: false
    metrics:
    - reports/summary.json:
        cache: false

  train_flow:
    desc: 'The deployed generator: the flow the cross-validation scores, trained on the training split.'
    cmd: python src/train_flow.py
    deps:
    - data/processed
    - src/train_flow.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - seed
    - threads
    - device
    - evaluate.flow
    outs:
    - models/flow
    - reports/runs/train_flow.json:
        cache: false

  package:
    desc: 'The model people use: bundle, model card and an MLflow pyfunc model, registered as `trajsynth`.'
    cmd: python src/package.py
    deps:
    - data/processed
    - data/raw
    - models/encoder
    - models/decoder
    - models/flow
    - reports/tables/decoder
    - src/package.py
    - conf/config.yaml
    - conf/data/synthetic.yaml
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
    - models/bundle
    - reports/model_card.md:
        cache: false
    - reports/registered_model.json:
        cache: false
    - reports/figures/deployed.png:
        cache: false
    - reports/runs/package.json:
        cache: false
