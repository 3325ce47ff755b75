"""Network architectures only (RAFT wrapper; later FlowNet, PhyDNet cells, Phy-UGen, U-Net)."""
