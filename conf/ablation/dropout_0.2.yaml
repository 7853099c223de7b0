# @package _global_
# dropout 0.2 on the LSTM outputs (the thesis's keep probability 0.8)
ablation: dropout_0.2
dropout: 0.2
