"""The networks: the DME encoder, the RNN-MDN decoder (its mixture head, fused loss and
sampler) and the whole-trajectory flow. The encoder's and the decoder's files save and load
their own weights; the flow's are saved with its generator (trajsynth.inference.flow)."""
