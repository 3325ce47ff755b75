"""LightningModules (training logic, logging) and their callbacks."""
