"""Tests of sim.physics.contact."""
