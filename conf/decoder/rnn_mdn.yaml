# LSTM mixture-density decoder (thesis Section 3-1-1): 2 x 256 LSTM with skip connections.
hidden_size: 256
num_layers: 2
eps: 1.0e-4
