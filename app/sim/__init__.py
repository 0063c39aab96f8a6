"""Synthetic flight logs: simulated vehicles and the writers that turn them into log files."""
