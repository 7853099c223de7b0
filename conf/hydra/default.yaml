# Hydra's own settings. Single runs write no folders (output_subdir null, run.dir the
# working directory); multirun always writes multirun.yaml into its sweep dir, so that
# goes under logs/ (git-ignored, never a DVC output).
defaults:
  - override job_logging: stdout

output_subdir: null
run:
  dir: .
sweep:
  dir: ${paths.logs}/multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S_%f}  # to the microsecond: sweeps started in one second get folders of their own
  subdir: ${hydra.job.num}
job:
  chdir: false
job_logging:
  formatters:
    simple:
      format: "[%(asctime)s][%(name)s][%(levelname)s] %(message)s"
callbacks:
  mlflow_sweep:  # a parent MLflow run per multirun, a summary table at the end
    _target_: trajsynth.tracking.sweep.SweepCallback
help:  # `--help`: the stage's own part (trajsynth.config.help), short; the whole config: --cfg job --resolve
  app_name: ${stage}
  header: |
    ${stage_help:${stage}}
  footer: |
    Override any value as key=value (python src/${stage}.py dropout=0.2), -m for a sweep (-m dropout=0,0.2).
    The whole config this run would use: --cfg job --resolve. Hydra's own flags: --hydra-help
  template: |
    ${hydra.help.header}

    Config groups (group=option):
    $APP_CONFIG_GROUPS

    ${hydra.help.footer}
