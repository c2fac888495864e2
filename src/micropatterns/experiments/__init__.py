"""Evaluations, figures, pages and the demo."""

