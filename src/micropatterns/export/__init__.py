"""Exports for other renderers: bakes (KTX2 and .bin), the GLSL include and the example page."""

