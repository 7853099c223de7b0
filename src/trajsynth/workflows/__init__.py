"""One function per pipeline stage: builds the pieces from a validated Config and runs them.

Stage scripts (src/<stage>.py) stay thin: they open the MLflow run and call these; tests
call them with a shrunk Config and temp paths.
"""
