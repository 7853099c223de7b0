# Primary config of the `report` stage: python src/report.py [key=value ...]
defaults:
  - config
  - _self_

stage: report
