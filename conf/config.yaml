# Defaults shared by every stage (lightning-hydra-template style). Each stage's primary
# config (conf/<stage>.yaml) starts from this list; the pipeline's params file comes after the
# groups, so the values DVC tracks win: params.yaml at the repository root for the synthetic
# pipeline (conf/params/synthetic.yaml links to it), pipelines/real/params.yaml for the real one
# (conf/params/real.yaml; experiment=real_data selects it).
defaults:
  - trajsynth_schema      # structured config: types and keys checked at compose time
  - paths: default        # every path derives from the repository root
  - hydra: default        # no output folders in the repo; multirun under logs/
  - tracking: default
  - params@_global_: synthetic  # the pipeline's params file: the data source and every tracked value
  - profile: null         # profile=quick|tiny, ad hoc only; DVC runs read the profile written into params.yaml
  - optional experiment: null   # experiment=<name>: conf/experiment files hold only what they change
  - optional ablation: null     # ablation=<name>: one of the thesis's ablations (conf/ablation)
  - hparams_search: null        # hparams_search=<name>: a sweep declared in config
  - _self_
