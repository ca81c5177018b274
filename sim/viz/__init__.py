"""Plots and animations of plant runs (matplotlib, Agg backend)."""
