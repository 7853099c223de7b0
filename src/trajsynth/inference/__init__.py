"""How a trained model answers a pair: below the evaluation, the bundle and the workflows, so
each of them samples, selects and retrieves the same way.

- generator: the RNN-MDN decoder with its normalisation, sampling a batch of contexts;
- flow: the whole-trajectory flow generator, its answers and its file format;
- decoding: where a decoder starts and which of its samples it returns;
- selection: minimum-Bayes-risk selection among candidates;
- retrieval: the DME neighbours, raw-feature neighbours and the retrieved pool.
"""
