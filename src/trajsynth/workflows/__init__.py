"""One entry point per pipeline stage, ``run_<stage>(c, run)``: from the validated Config ``c``
it reads the stage's inputs, runs the library, writes the stage's outputs and records metrics and
artifacts in the stage's MLflow run ``run`` (trajsynth.stage.StageRunContext); it returns what
the stage script logs and hands its sweeper.

Stage scripts (src/<stage>.py) stay thin and alike: Hydra main, run_stage, one run_<stage> call,
one log line, the sweep metric. The functions beside the entry points take explicit arguments,
for the tests.
"""
