"""`python src/generate.py`: trajectories for a new point cloud and instruction from a trained model
(the same command as the console script `trajsynth-generate`; see trajsynth.generation.cli)."""

from trajsynth.generation.cli import main

if __name__ == "__main__":
    main()
