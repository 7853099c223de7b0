# null: MLFLOW_TRACKING_URI if set, else the embedded SQLite store <root>/mlflow.db
uri: null
experiment: trajsynth
connect_timeout_s: 10.0
fallback_local: false
