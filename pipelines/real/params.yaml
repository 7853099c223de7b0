# The real pipeline's tracked values (pipelines/real/dvc.yaml; experiment=real_data selects this
# file through conf/params/real.yaml). Its own file, as DVC has one params file per pipeline, so
# that a profile or an edit in the synthetic pipeline's params.yaml never stales this pipeline or
# overwrites reports/real. The values are the synthetic pipeline's but for the data source.
# Edit here, or: dvc exp run pipelines/real/dvc.yaml -S pipelines/real/params.yaml:dropout=0.2
defaults:
  - /data: dme_npy         # the real Robobarista export (../shared/data/robobarista-dme)
  - _self_

seed: 0                    # every random source derives from it
profile_name: none         # the profile these values come from (set by python -m trajsynth.config.profile)
threads: 0                 # torch/numba threads per process; 0 = auto: the cores divided by the jobs run at once
device: auto               # auto | cpu | cuda: where torch trains and generates (auto: CUDA when present)

data:
  strict: false            # true: a malformed demonstration stops preprocess
  test_fraction: 0.2       # held-out share of objects (pairs for dme_npy) without folds.json
  max_file_bytes: 67108864 # 64 MiB: a larger raw file is refused unread (the synthetic set's largest is 16 kB)
  max_extract_bytes: 1073741824 # 1 GiB: most an archive or a data.path folder may hold (synthetic raw set: 14 MB; DME export: 6.2 MB)
  max_members: 50000       # most files, folders and links in it (synthetic raw set: 2,564 files)
  synthetic:               # the synthetic generator (data=synthetic)
    n_objects: 116
    n_parts: 249
    n_instructions: 250
    n_demos: 1225
    n_users: 71
    min_waypoints: 3
    max_waypoints: 20
    sloppy_fraction: 0.1
    points_per_part: 400
    # difficulty (0 everywhere: six cleanly separated families, near-perfect retrieval)
    family_overlap: 0.4         # share of parts shaped like a look-alike family's (half as many levers pushed down like buttons)
    user_style: 1.0             # spread of each user's persistent habits (offsets, start, height, orientation, speed); 0 = all alike
    instruction_ambiguity: 0.3  # share of manual steps worded vaguely enough to fit several families
    part_pose_spread: 90.0      # degrees a part may turn about the vertical (parts do not all face the robot)

preprocess:
  grid_cells: 10
  voxel_sizes: [0.01, 0.025]
  interp_step_m: 0.01
  interp_step_deg: 5.0
  encoder_waypoints: 15
  decoder_waypoints: 25

encoder:                    # the Deep Multimodal Embedding's sizes (thesis Section 4-2)
  embed_dim: 25             # M, the shared embedding size
  h_pc: 150
  h_lang: 175
  h_pair: 100
  h_traj1: 100
  h_traj2: 75
  activation: relu

train_encoder:
  iterations: 20000
  batch_size: 256
  lr: 0.001
  lr_decay: 0.9
  decay_every: 10000
  negatives: all           # all | most_violating
  t_s: 8.0
  t_d: 10.0
  margin_scale: 0.2
  eval_every: 500
  checkpoint_every: 1000

decoder:                    # the LSTM mixture-density decoder (thesis Section 3-1-1): 2 x 256 LSTM, skip connections
  hidden_size: 256          # LSTM units per layer (Section 5-4-1)
  num_layers: 2
  eps: 1.0e-4               # Sigma = L L^T + eps I (Equation 3-12)

train_decoder:
  epochs: 100
  batch_size: 20
  lr: 0.001
  lr_decay: 0.98
  clip: 10.0
  n_hallucinated: 100       # hallucinated trajectories per initial gripper status (Table 5-1)
  bias: 0.0                 # sampling bias b of the synthesis tables (Equations 3-17, 3-18)
  n_samples: 10             # generated trajectories per test pair
  variants: [none, start_pose, embedding, full]   # context variants of Table 5-3
  n_figures: 6
  # early stopping (issue 23): the decoders overfit after epoch 25-35 (test loss 32 -> 73 by epoch 100,
  # synthetic), so every variant stops once its validation loss has not improved for `patience` epochs
  # and keeps its best epoch; the validation groups are val_fraction of the training pairs. 0 = all epochs
  patience: 8
  val_fraction: 0.15

ablations:                  # the ablations stage: one short decoder training per conf/ablation file
  epochs: 15
  n_samples: 5

evaluate:                   # the cross-validated evaluation (stages crossval, headline)
  n_folds: 5                # grouped folds: no object (export: group of pairs) in two folds
  fold: 0                   # one job's fold; the crossval sweep sets it for every fold
  val_fraction: 0.15        # validation groups carved out of each fold's training pairs
  models: [none, full]      # decoder context variants scored beside the baselines
  encoder_iterations: 8000  # at most; the snapshot with the best validation retrieval is kept
  encoder_patience: 4000    # steps without a better snapshot before a fold's encoder stops (0 = never). The
                            #   folds of acc9518 improved at most 4000 steps apart (fold 1: 1000 -> 5000), so
                            #   they keep the snapshots they kept with 8000 steps, in 79% of the steps
  max_epochs: 60            # at most; early stopping on the validation loss stops sooner
  patience: 8
  bias_grid: [0.0, 1.0, 3.0]   # sampling biases; the validation pairs choose one per model
  n_samples: 10
  k: 5                      # neighbours of the k-NN medoid baseline
  chance_draws: 10
  # The retrieved pool: the demonstrations of the pool_pairs raw-feature nearest training pairs,
  # each weighted exp((cosine - best cosine) / pool_temperature). These two are what the deployed
  # model (package) and the synthetic pipeline use; in crossval each fold chooses its own pair from
  # the grids below on its own validation pairs (raw_pool_mbr's headline metric).
  pool_pairs: 5
  pool_temperature: 0.035
  pool_pairs_grid: [3, 5, 10]
  pool_temperature_grid: [0.02, 0.035, 0.07]
  control_candidates: 100   # random_replay_rmbr: random training demonstrations it selects among (as rstart_rmbr's samples)
  # How else each decoder variant answers (trajsynth.inference.decoding): rows rnn_mdn_<variant>_<name>,
  # each with its bias chosen on each fold's validation pairs. n_candidates is fixed here, before any
  # fold runs (it was first looked at on an earlier fold 0's validation pairs: 30 / 100 / 300 samples).
  decodings:
    - {name: mbr, start: nn, selection: self, n_candidates: 30}            # the medoid of 30 samples
    - {name: rstart, start: pool, selection: none, n_candidates: 10}       # started from the pool's pick
    - {name: rstart_mbr, start: pool, selection: self, n_candidates: 30}
    - {name: rstart_rmbr, start: pool, selection: pool, n_candidates: 100} # the sample the pool agrees with
  guided: true              # also a decoder whose context carries the pool pick's trajectory (rows rnn_mdn_guided*)
  flow:                     # a whole-trajectory generator: conditional flow matching over the 25 waypoints in the
    enabled: true           # part frame, conditioned on the raw features (rows flow_mbr, flow_rmbr; docs/results.md)
    iterations: 3000
    batch_size: 128
    lr: 0.001
    hidden: 512             # explored on fold 0's validation pairs: flow_rmbr 8.55 at 512 against 8.84 at 256
    blocks: 3
    dropout: 0.1
    feature_dim: 32
    feature_scale: 0.43     # validation pairs of folds 0, 2 (explored before the run): 0.43 better than 1.0
    noise_grid: [0.25, 0.5, 1.0]
    mbr_candidates: 30
    rmbr_candidates: 100
    sample_steps: 4         # validation pairs of folds 0, 2 (scripts/explore_flow.py --sample-steps 16 4, before
                            #   the run): best flow_rmbr 8.35 / 10.5 at 4 steps, 8.66 / 10.5 at 16; flow_mbr 10.9 /
                            #   13.3 against 11.6 / 12.9; a quarter of the network evaluations
  bootstrap_resamples: 2000
  training_draw: 0          # which draw of the folds' training seeds: 0 is the headline; the seed spread adds 1 and 2
  groups:                   # the export has no object ids: how its pairs are grouped
    adjacent_corr: 0.9      # consecutive rows (sorted by point-cloud file) this alike: one object
    duplicate_corr: 0.999   # any two grids this alike: one part
    same_instruction: true  # word-for-word the same instruction: one group
    copy_tolerance_m: 0.001 # every waypoint this close: a copy (kept out of the fold that holds the other out)

package:                    # the model `package` bundles, logs to MLflow and registers (docs/generation.md)
  generator: flow           # who answers: the generator row best on the real export's validation pairs
                            #   (reports/real/validation.csv: flow_rmbr); each request may change it
  variant: full             # the train_decoder model bundled beside it (generator=rnn_mdn)
  decoding: rstart_rmbr     # how (an evaluate.decodings name): from the retrieved pool's pick, the sample the
                            #   pool agrees with most (rnn_mdn_full_rstart_rmbr; the flow's flow_rmbr)
  bias: 0.0                 # rnn_mdn's sampling bias
  noise_scale: 0.5          # the flow's: the median of flow_rmbr's choices on the folds' validation pairs (0.5, 1, 0.5, 0.5, 0.5)
  max_samples: 100          # the most trajectories one request may ask for
  registered_name: trajsynth

# decoder knobs a sweep varies (top-level: python src/train_decoder.py -m dropout=0,0.2)
alpha: 1.0
beta: 1.0
gamma: 100.0
dropout: 0.0
n_mix_trans: 5
n_mix_rot: 5
context: full              # none | start_pose | embedding | full
