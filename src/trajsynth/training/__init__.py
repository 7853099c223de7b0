"""Training loops (the DME encoder, the RNN-MDN decoder, the flow) and their resumable checkpoints."""
