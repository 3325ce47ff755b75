"""Losses: image similarity, flow smoothness, the unsupervised registration losses of U-RAFT, Phy-UGen's losses and
the U-Net's segmentation loss."""
