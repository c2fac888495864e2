"""Image loading and checks, and atomic writes. Nothing above errors."""

