"""Benchmarks: CPU, GPU, phasor and browser."""

