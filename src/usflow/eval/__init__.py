"""Metrics, thesis experiments, tables and figures."""
