"""trajsynth: learning robot manipulation trajectories from demonstrations.

Implements the MSc thesis "Generating Robotic Manipulation Trajectories with
Neural Networks": a Deep Multimodal Embedding encoder (Sung et al.) and an
LSTM mixture-density decoder, evaluated with DTW-MT on Robobarista.
"""

__version__ = "0.1.0"

# Before any module of the package loads numpy or torch: their kernels at one instruction set, so
# a machine with AVX-512 computes the bits an AVX2 machine does (numerics.py says why).
from .numerics import pin_instruction_set  # noqa: E402

pin_instruction_set()
