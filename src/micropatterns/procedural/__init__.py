"""Procedural noises through the method: Gabor and phasor noise."""

