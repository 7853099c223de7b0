"""The networks: the DME encoder, the RNN-MDN decoder (its mixture head, fused loss and
sampler) and the whole-trajectory flow; each model file saves and loads its own weights."""
