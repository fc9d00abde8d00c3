"""Instability watch, checkpoints and resume."""
