# USFLOW_ROOT is set by the entry points to the repository root.
root_dir: ${oc.env:USFLOW_ROOT,.}
data_dir: ${paths.root_dir}/data
log_dir: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}
