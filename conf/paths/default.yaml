# All paths from one place: the repository root, found from the package's own file.
root: ${repo_root:}
params: ${.root}/params.yaml   # the pipeline's params file (experiment=real_data: pipelines/real/params.yaml)
data: ${.root}/data
raw: ${.data}/raw
processed: ${.data}/processed
dtw: ${.data}/dtw
contexts: ${.data}/contexts
models: ${.root}/models
bundle: ${.models}/bundle
reports: ${.root}/reports
figures: ${.reports}/figures
metrics: ${.reports}/metrics
logs: ${.root}/logs
shared: ${shared_root:}
