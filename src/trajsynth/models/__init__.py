"""Decoder models: the RNN mixture density network and its sampler."""
