"""LEAN-mapped shading of a pattern's slopes: the model and its CPU render."""

