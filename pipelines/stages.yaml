# The one source of both DVC pipelines: `python -m trajsynth.config.dvc_yaml` writes dvc.yaml
# (synthetic) and pipelines/real/dvc.yaml (real) from it, and a test fails when either differs.
#
# Each stage is described once: the data it reads (`deps`), the params keys it reads (`params`,
# from its pipeline's params file) and what it writes (`outs`, `metrics`). $data, $models and
# $reports are the pipeline's folders. A list is the same for both pipelines; {all: [...],
# synthetic: [...], real: [...]} adds to `all` what one pipeline alone has. The renderer adds the
# rest of `deps` by one rule: the stage's script, every conf/ file it composes (conf/params/
# aside: DVC tracks those values key by key) and every src/trajsynth package its script imports.

pipelines:
  synthetic:
    file: dvc.yaml
    folders: {data: data, models: models, reports: reports}
    params: params.yaml
    overrides: []
    header: |
      The synthetic pipeline (`dvc repro`). Every stage runs one Hydra script; its values come from
      params.yaml (through conf/params/synthetic.yaml), so `params:` lists exactly the keys each stage
      reads and `dvc repro` reruns the stages whose params or deps changed. The one metrics file is
      reports/summary.json (the report stage's dozen headline numbers, so `dvc exp show` fits a
      screen); each stage's full numbers (reports/metrics/, the tables) are plain outputs. Each stage
      also writes reports/runs/<stage>.json, the MLflow run behind its outputs, which the report
      cites. Nothing is `persist`: every stage can be restored from DVC's run-cache.
    stages: [download, preprocess, dtw_matrix, train_encoder, export_contexts, tsne, train_decoder, ablations,
      report, train_flow, package]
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
            reports/plots/decoder_curves.json: [train/loss, val/loss, test/loss, train/nll_trans, train/nll_rot,
              train/nll_gripper]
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

  real:
    file: pipelines/real/dvc.yaml
    wdir: ../..
    folders: {data: data/real, models: models/real, reports: reports/real}
    params: pipelines/real/params.yaml
    overrides: [experiment=real_data]
    header: |
      The real Robobarista export (data=dme_npy, ../shared/data/robobarista-dme) as a pipeline of its
      own, with its own dvc.lock beside this file:   dvc repro pipelines/real/dvc.yaml
      Every stage is the synthetic pipeline's script with experiment=real_data (data/real,
      models/real, reports/real), plus the cross-validated evaluation (crossval, headline); tsne and
      the ablations are the synthetic pipeline's only. Commands run from the repository root (wdir);
      params come from pipelines/real/params.yaml, this pipeline's own (the synthetic pipeline's
      params.yaml never reaches it). reports/real/summary.json is the only metrics file and each
      stage records its MLflow run in reports/real/runs/<stage>.json.
    stages: [download, preprocess, dtw_matrix, train_encoder, export_contexts, train_decoder, crossval, headline,
      report, train_flow, package]

stages:
  download:
    desc: The raw data of the pipeline's source under $data/raw.
    params: [defaults, seed, data]
    outs:
      - $data/raw
      - $reports/runs/download.json: {cache: false}

  preprocess:
    desc: Grids, bags of words, resampled trajectories and the split, in $data/processed.
    deps: [$data/raw]
    params: [defaults, seed, data.strict, data.test_fraction, data.max_file_bytes, preprocess]
    outs:
      - $data/processed
      - $reports/metrics/data_card.json: {cache: false}
      - $reports/runs/preprocess.json: {cache: false}

  dtw_matrix:
    desc: "DTW-MT between every two demonstrations: the encoder's loss, every expert lookup."
    deps: [$data/processed]
    params: [defaults, seed, threads]
    outs:
      - $data/dtw
      - $reports/runs/dtw_matrix.json: {cache: false}

  train_encoder:
    desc: The Deep Multimodal Embedding (thesis chapter 4) and its retrieval baselines.
    deps: [$data/processed, $data/dtw]
    params: [defaults, seed, threads, device, train_encoder, encoder]
    outs:
      - $models/encoder
      - $reports/figures/encoder
      - $reports/metrics/encoder.json: {cache: false}
      - $reports/runs/train_encoder.json: {cache: false}
      - $reports/plots/encoder_curves.json: {cache: false}  # the synthetic pipeline's plots draw it

  export_contexts:
    desc: "The encoder's context vectors of every pair and demonstration: the decoder's input."
    deps: [$data/processed, $data/dtw, $models/encoder]
    params: [defaults, seed]
    outs:
      - $data/contexts
      - $reports/runs/export_contexts.json: {cache: false}

  tsne:
    desc: The t-SNE map of the pair embeddings (thesis Figure 5-16).
    deps: [$data/processed, $data/contexts]
    params: [defaults, seed]
    outs:
      - $reports/figures/tsne
      - $reports/runs/tsne.json: {cache: false}
      - $reports/plots/tsne.json: {cache: false}

  train_decoder:
    desc: One RNN-MDN per context variant (thesis chapter 5), then Tables 5-1 to 5-5 and their figures.
    deps: [$data/processed, $data/contexts]
    params: [defaults, seed, threads, device, train_decoder, decoder, alpha, beta, gamma, dropout, n_mix_trans,
      n_mix_rot, context, evaluate.groups]
    outs:
      - $models/decoder
      - $reports/figures/decoder
      - $reports/tables/decoder: {cache: false}
      - $reports/metrics/decoder.json: {cache: false}
      - $reports/runs/train_decoder.json: {cache: false}
      - $reports/plots/decoder_curves.json: {cache: false}

  ablations:
    desc: "The thesis's ablations as one Hydra sweep: one short decoder training per conf/ablation file."
    deps: [$data/processed, $data/contexts, $models/encoder]
    params: [defaults, seed, device, ablations, evaluate.val_fraction, train_decoder, decoder, alpha, beta, gamma,
      dropout, n_mix_trans, n_mix_rot, context]
    outs:
      - $reports/ablations.csv: {cache: false}
      - $reports/metrics/ablations.json: {cache: false}
      - $reports/runs/ablations.json: {cache: false}

  crossval:
    desc: "The cross-validated evaluation, one job per fold: every method on the fold's test pairs."
    deps: [$data/processed, $data/dtw]
    params: [defaults, seed, device, evaluate, train_encoder, train_decoder, encoder, decoder, alpha, beta, gamma,
      dropout, n_mix_trans, n_mix_rot]
    outs:
      - $reports/crossval
      - $reports/runs/crossval.json: {cache: false}

  headline:
    desc: The table over all folds, its verdict and figure.
    deps: [$reports/crossval]
    params: [seed, evaluate.n_folds, evaluate.bootstrap_resamples, evaluate.models]
    outs:
      - $reports/headline.csv: {cache: false}
      - $reports/validation.csv: {cache: false}
      - $reports/target.json: {cache: false}
      - $reports/pair_scores.parquet: {cache: false}  # the folds' test scores it aggregates (checked by tests)
      - $reports/folds.csv: {cache: false}  # every fold's pairs, their groups and roles (checked by tests)
      - $reports/figures/headline.png: {cache: false}
      - $reports/metrics/headline.json: {cache: false}
      - $reports/runs/headline.json: {cache: false}

  report:
    desc: "The report, Markdown and HTML: every stage's numbers beside the thesis's, citing each stage's run."
    deps:
      all:
        - $reports/runs/download.json
        - $reports/runs/preprocess.json
        - $reports/runs/dtw_matrix.json
        - $reports/runs/train_encoder.json
        - $reports/runs/export_contexts.json
        - $reports/runs/train_decoder.json
        - $reports/metrics/data_card.json
        - $reports/metrics/encoder.json
        - $reports/metrics/decoder.json
        - $reports/plots/decoder_curves.json
        - $reports/figures/encoder
        - $reports/figures/decoder
        - $reports/tables/decoder
      synthetic:
        - $reports/runs/tsne.json
        - $reports/runs/ablations.json
        - $reports/figures/tsne
        - $reports/ablations.csv
      real:
        - $reports/runs/crossval.json
        - $reports/runs/headline.json
        - $reports/crossval
        - $reports/headline.csv
        - $reports/validation.csv
        - $reports/target.json
        - $reports/figures/headline.png
    params: [profile_name]  # a profile's run is labelled as one
    outs:
      - $reports/report.md: {cache: false}
      - $reports/report.html: {cache: false}
      - $reports/figures/report: {cache: false}
      - $reports/runs/report.json: {cache: false}
    metrics:  # the only one: the pipeline's headline numbers, what `dvc exp show` shows
      - $reports/summary.json: {cache: false}

  train_flow:
    desc: "The deployed generator: the flow the cross-validation scores, trained on the training split."
    deps: [$data/processed]
    params: [seed, threads, device, evaluate.flow]
    outs:
      - $models/flow
      - $reports/runs/train_flow.json: {cache: false}

  package:
    desc: "The model people use: bundle, model card and an MLflow pyfunc model, registered as `trajsynth`."
    deps:
      all:
        - $data/processed
        - $data/raw  # the input example: a test pair's point cloud
        - $models/encoder
        - $models/decoder
        - $models/flow
      synthetic: [$reports/tables/decoder]  # the model card's scores (Table 5-3)
      real: [$reports/headline.csv]  # the model card's scores (cross-validated)
    params: [seed, profile_name, package, evaluate.pool_pairs, evaluate.pool_temperature, evaluate.decodings,
      evaluate.flow.mbr_candidates, evaluate.flow.rmbr_candidates, preprocess.grid_cells, preprocess.voxel_sizes]
    outs:
      - $models/bundle
      - $reports/model_card.md: {cache: false}
      - $reports/registered_model.json: {cache: false}
      - $reports/figures/deployed.png: {cache: false}
      - $reports/runs/package.json: {cache: false}
