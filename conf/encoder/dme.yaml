# Deep Multimodal Embedding (Sung et al.), sizes of thesis Section 4-2.
embed_dim: 25
h_pc: 150
h_lang: 175
h_pair: 100
h_traj1: 100
h_traj2: 75
activation: relu
