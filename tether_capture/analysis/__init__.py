"""Analyses built on the core: trajectories, tables, searches, control optimisation."""
