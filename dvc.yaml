# The synthetic pipeline. Every stage runs one Hydra script; its values come from params.yaml
# (through conf/params/synthetic.yaml), so `params:` below lists exactly the keys each stage reads
# and `dvc repro` reruns the stages whose params or deps changed. The one metrics file is
# reports/summary.json (the report stage's dozen headline numbers, so `dvc exp show` fits a
# screen); each stage's full numbers (reports/metrics/, the tables) are plain outputs. Each
# stage also writes reports/runs/<stage>.json, the MLflow run behind its outputs, which the
# report cites. Nothing is `persist`: every stage can be restored from DVC's run-cache.
plots:
  - encoder_loss:
      template: linear
      title: "Encoder: loss per training step, training and test pairs"
      x_label: training step
      y_label: loss
      x: step
      y:
        reports/plots/encoder_curves.json: [train/loss, test/loss]
  - encoder_constraints:
      template: linear
      title: "Encoder: share of its ranking constraints satisfied"
      x_label: training step
      y_label: share satisfied
      x: step
      y:
        reports/plots/encoder_curves.json: [train/constraints_satisfied, test/constraints_satisfied]
  - decoder_loss:
      template: linear
      title: "Decoder (main variant): losses per epoch"
      x_label: epoch
      y_label: negative log-likelihood
      x: step
      y:
        reports/plots/decoder_curves.json: [train/loss, val/loss, test/loss, train/nll_trans, train/nll_rot, train/nll_gripper]
  - decoder_dtw_mt:
      template: linear
      title: "Decoder (main variant): teacher-forced DTW-MT per epoch"
      x_label: epoch
      y_label: DTW-MT (lower is better)
      x: step
      y:
        reports/plots/decoder_curves.json: [train/dtw_mt_tf, test/dtw_mt_tf]
  - tsne:
      template: scatter
      title: "t-SNE map of the encoder's embedding of the pairs"
      x_label: t-SNE 1
      y_label: t-SNE 2
      x: x
      y:
        reports/plots/tsne.json: y

stages:
  download:
    cmd: python src/download.py
    deps:
      - src/download.py
      - conf/download.yaml
      - conf/config.yaml
      - conf/data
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
      - defaults
      - seed
      - data
    outs:
      - data/raw
      - reports/runs/download.json:
          cache: false

  preprocess:
    cmd: python src/preprocess.py
    deps:
      - data/raw
      - src/preprocess.py
      - conf/preprocess.yaml
      - conf/config.yaml
      - conf/data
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
      - defaults
      - seed
      - data.strict
      - data.test_fraction
      - preprocess
    outs:
      - data/processed
      - reports/metrics/data_card.json:
          cache: false
      - reports/runs/preprocess.json:
          cache: false

  dtw_matrix:  # DTW-MT between every two demonstrations: the encoder's loss, every expert lookup
    cmd: python src/dtw_matrix.py
    deps:
      - data/processed
      - src/dtw_matrix.py
      - conf/dtw_matrix.yaml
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
      - defaults
      - seed
      - threads
    outs:
      - data/dtw
      - reports/runs/dtw_matrix.json:
          cache: false

  train_encoder:
    cmd: python src/train_encoder.py
    deps:
      - data/processed
      - data/dtw
      - src/train_encoder.py
      - conf/train_encoder.yaml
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
      - reports/plots/encoder_curves.json:  # drawn by the plots above (encoder_loss, encoder_constraints)
          cache: false

  export_contexts:
    cmd: python src/export_contexts.py
    deps:
      - data/processed
      - data/dtw
      - models/encoder
      - src/export_contexts.py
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
      - defaults
      - seed
    outs:
      - data/contexts
      - reports/runs/export_contexts.json:
          cache: false

  tsne:
    cmd: python src/tsne.py
    deps:
      - data/processed
      - data/contexts
      - src/tsne.py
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
      - src/trajsynth/stage.py
      - src/trajsynth/tracking
      - src/trajsynth/training
      - src/trajsynth/workflows
    params:
      - defaults
      - seed
    outs:
      - reports/figures/tsne
      - reports/runs/tsne.json:
          cache: false
      - reports/plots/tsne.json:  # drawn by the plot tsne above
          cache: false

  train_decoder:
    cmd: python src/train_decoder.py
    deps:
      - data/processed
      - data/contexts
      - src/train_decoder.py
      - conf/train_decoder.yaml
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
    outs:
      - models/decoder
      - reports/figures/decoder
      - reports/tables/decoder
      - reports/metrics/decoder.json:
          cache: false
      - reports/runs/train_decoder.json:
          cache: false
      - reports/plots/decoder_curves.json:  # drawn by the plots above (decoder_loss, decoder_dtw_mt)
          cache: false

  ablations:
    cmd: python src/ablations.py
    deps:
      - data/processed
      - data/contexts
      - models/encoder
      - src/ablations.py
      - conf/ablations.yaml
      - conf/ablation
      - conf/hparams_search/ablations.yaml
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
    cmd: python src/report.py
    deps:
      - reports/runs/download.json  # the runs the report cites
      - reports/runs/preprocess.json
      - reports/runs/dtw_matrix.json
      - reports/runs/train_encoder.json
      - reports/runs/export_contexts.json
      - reports/runs/tsne.json
      - reports/runs/train_decoder.json
      - reports/runs/ablations.json
      - reports/metrics/data_card.json
      - reports/metrics/encoder.json
      - reports/metrics/decoder.json
      - reports/ablations.csv
      - reports/figures/tsne
      - reports/figures/decoder
      - reports/tables/decoder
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
      - profile_name  # a profile's run is labelled as one
    outs:
      - reports/report.md:
          cache: false
      - reports/report.html:
          cache: false
      - reports/figures/report:
          cache: false
      - reports/runs/report.json:
          cache: false
    metrics:  # the only one: the pipeline's headline numbers, what `dvc exp show` shows
      - reports/summary.json:
          cache: false

  train_flow:  # the deployed generator: the flow the cross-validation scores, trained on the training split
    cmd: python src/train_flow.py
    deps:
      - data/processed
      - src/train_flow.py
      - conf/train_flow.yaml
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
      - seed
      - threads
      - device
      - evaluate.flow
    outs:
      - models/flow
      - reports/runs/train_flow.json:
          cache: false

  package:  # the model people use: bundle + model card + an MLflow pyfunc model, registered as `trajsynth`
    cmd: python src/package.py
    deps:
      - data/processed
      - data/raw  # the input example: a test pair's point cloud
      - models/encoder
      - models/decoder
      - models/flow
      - reports/tables/decoder  # the model card's scores (Table 5-3)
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
      - models/bundle
      - reports/model_card.md:
          cache: false
      - reports/registered_model.json:
          cache: false
      - reports/figures/deployed.png:  # the deployed model's answers beside expert and retrieval, over the part
          cache: false
      - reports/runs/package.json:
          cache: false
