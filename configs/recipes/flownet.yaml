# The unsupervised FlowNet baseline trained by U-RAFT's recipe (configs/recipes/uraft.yaml): the same stages, data,
# losses and steps, so that the comparison isolates the architecture. What `python train.py model=flownet loss=...`
# runs (recipe: auto); `recipe=null` trains one job.
base: uraft
overrides: [model=flownet, "model.name=flownet_${oc.select:loss.kind,pretrained}"]
