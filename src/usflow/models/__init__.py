"""Network architectures only (RAFT wrapper, FlowNetS, PhyDNet cells, Phy-UGen, the U-Net)."""
