"""Peer engines for side-by-side benchmarks: the same tether built in MuJoCo."""
