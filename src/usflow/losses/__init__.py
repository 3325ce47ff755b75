"""Losses: image similarity, flow smoothness, and the unsupervised registration losses of U-RAFT."""
