"""Network architectures only (RAFT wrapper, FlowNetS; later PhyDNet cells, Phy-UGen, U-Net)."""
