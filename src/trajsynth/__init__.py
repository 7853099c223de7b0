"""trajsynth: learning robot manipulation trajectories from demonstrations.

Implements the MSc thesis "Generating Robotic Manipulation Trajectories with
Neural Networks": a Deep Multimodal Embedding encoder (Sung et al.) and an
LSTM mixture-density decoder, evaluated with DTW-MT on Robobarista.
"""

__version__ = "0.1.0"
