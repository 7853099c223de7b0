# The pipeline. Every stage runs one Hydra script; its values come from params.yaml
# (through conf/params.yaml), so `params:` below lists exactly the keys each stage reads
# and `dvc repro` reruns the stages whose params or deps changed.
plots:
  - encoder_loss:
      template: linear
      x: step
      y:
        reports/plots/encoder_curves.json: [train/loss, test/loss]
  - encoder_constraints:
      template: linear
      x: step
      y:
        reports/plots/encoder_curves.json: [train/constraints_satisfied, test/constraints_satisfied]
  - decoder_loss:
      template: linear
      x: step
      y:
        reports/plots/decoder_curves.json: [train/loss, test/loss, train/nll_trans, train/nll_rot, train/nll_gripper]
  - decoder_dtw_mt:
      template: linear
      x: step
      y:
        reports/plots/decoder_curves.json: [train/dtw_mt_tf, test/dtw_mt_tf]
  - tsne:
      template: scatter
      x: x
      y:
        reports/plots/tsne.json: y

stages:
  download:
    cmd: python src/download.py
    deps:
      - src/download.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/synthetic.py
      - src/trajsynth/data/raw_writer.py
      - src/trajsynth/data/download.py
      - src/trajsynth/data/dme_npy.py
      - conf/download.yaml
      - conf/config.yaml
      - conf/data
      - conf/profile
    params:
      - defaults
      - seed
      - data
    outs:
      - data/raw

  preprocess:
    cmd: python src/preprocess.py
    deps:
      - data/raw
      - src/preprocess.py
      - src/trajsynth/data/sources.py
      - src/trajsynth/data/raw_reader.py
      - src/trajsynth/data/dme_npy.py
      - src/trajsynth/data/preprocess.py
      - src/trajsynth/data/difficulty.py
      - src/trajsynth/data/resample.py
      - src/trajsynth/data/features.py
      - src/trajsynth/data/offsets.py
      - src/trajsynth/data/splits.py
      - src/trajsynth/data/processed.py
      - conf/preprocess.yaml
      - conf/config.yaml
      - conf/data
      - conf/profile
    params:
      - defaults
      - seed
      - data.strict
      - data.test_fraction
      - preprocess
    outs:
      - data/processed
    metrics:
      - reports/metrics/data_card.json:
          cache: false

  train_encoder:
    cmd: python src/train_encoder.py
    deps:
      - data/processed
      - src/train_encoder.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/models/encoder.py
      - src/trajsynth/training/encoder_training.py
      - src/trajsynth/training/checkpoint.py
      - src/trajsynth/evaluation/baselines.py
      - src/trajsynth/metrics/dtw.py
      - conf/train_encoder.yaml
      - conf/encoder
    params:
      - defaults
      - seed
      - threads
      - device
      - train_encoder
    outs:
      - models/encoder
      - data/dtw:
          persist: true  # the DTW-MT matrix: kept between runs, recomputed only when the demonstrations change
      - reports/figures/encoder
    metrics:
      - reports/metrics/encoder.json:
          cache: false
    plots:
      - reports/plots/encoder_curves.json:
          cache: false

  export_contexts:
    cmd: python src/export_contexts.py
    deps:
      - data/processed
      - data/dtw
      - models/encoder
      - src/export_contexts.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/data/contexts.py
    params:
      - defaults
      - seed
    outs:
      - data/contexts

  tsne:
    cmd: python src/tsne.py
    deps:
      - data/contexts
      - src/tsne.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/plots/embedding.py
    params:
      - defaults
      - seed
    outs:
      - reports/figures/tsne
    plots:
      - reports/plots/tsne.json:
          cache: false

  train_decoder:
    cmd: python src/train_decoder.py
    deps:
      - data/processed
      - data/contexts
      - src/train_decoder.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/decoder.py
      - src/trajsynth/models/decoder.py
      - src/trajsynth/models/mdn.py
      - src/trajsynth/models/sampling.py
      - src/trajsynth/training/decoder_training.py
      - src/trajsynth/training/checkpoint.py
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/plots/trajectories.py
      - conf/train_decoder.yaml
      - conf/decoder
    params:
      - defaults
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
      - models/decoder
      - reports/figures/decoder
      - reports/tables/decoder
    metrics:
      - reports/metrics/decoder.json:
          cache: false
    plots:
      - reports/plots/decoder_curves.json:
          cache: false

  ablations:
    cmd: python src/ablations.py
    deps:
      - data/processed
      - data/contexts
      - models/encoder
      - src/ablations.py
      - src/trajsynth/device.py
      - src/trajsynth/workflows/ablations.py
      - src/trajsynth/workflows/decoder.py
      - src/trajsynth/workflows/encoder.py
      - src/trajsynth/data/groups.py
      - src/trajsynth/models
      - src/trajsynth/training/decoder_training.py
      - src/trajsynth/evaluation
      - src/trajsynth/metrics
      - src/trajsynth/tracking/sweep.py
      - conf/ablations.yaml
      - conf/ablation
      - conf/hparams_search/ablations.yaml
      - conf/decoder
    params:
      - defaults
      - seed
      - device
      - ablations
      - evaluate.val_fraction
      - train_decoder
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
    metrics:
      - reports/metrics/ablations.json:
          cache: false

  report:
    cmd: python src/report.py
    deps:
      - reports/metrics/data_card.json
      - reports/metrics/encoder.json
      - reports/metrics/decoder.json
      - reports/ablations.csv
      - reports/figures/tsne
      - reports/figures/decoder
      - reports/tables/decoder
      - src/report.py
      - src/trajsynth/workflows/report.py
      - src/trajsynth/report
    outs:
      - reports/report.md:
          cache: false
      - reports/report.html:
          cache: false
      - reports/figures/report:
          cache: false

  package:  # the model people use: bundle + model card + an MLflow pyfunc model, registered as `trajsynth`
    cmd: python src/package.py
    deps:
      - data/processed
      - data/raw  # the input example: a test pair's point cloud
      - models/encoder
      - models/decoder
      - reports/tables/decoder  # the model card's scores (Table 5-3)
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
      - models/bundle
      - reports/model_card.md:
          cache: false
      - reports/registered_model.json:
          cache: false
