# Hydra's own settings. Single runs write no folders (output_subdir null, run.dir the
# working directory); multirun always writes multirun.yaml into its sweep dir, so that
# goes under logs/ (git-ignored, never a DVC output).
defaults:
  - override job_logging: stdout

output_subdir: null
run:
  dir: .
sweep:
  dir: ${paths.logs}/multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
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
help:  # `--help`: the stage's own description (trajsynth.config.help) before Hydra's listing
  app_name: ${stage}
  header: |
    ${stage_help:${stage}}
  footer: |
    Override any value as key=value (python src/${stage}.py dropout=0.2); -m for a sweep. Hydra's own flags: --hydra-help
  template: |
    ${hydra.help.header}

    == Configuration groups (group=option) ==
    $APP_CONFIG_GROUPS

    == Config (the values this run would use) ==
    $CONFIG

    ${hydra.help.footer}
