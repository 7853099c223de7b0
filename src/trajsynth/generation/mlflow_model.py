"""The pyfunc model "from code" (MLflow logs this file instead of pickling an object)."""

import mlflow

from trajsynth.generation.pyfunc import TrajsynthModel

mlflow.models.set_model(TrajsynthModel())
