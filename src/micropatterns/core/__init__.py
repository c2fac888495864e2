"""The method in NumPy: noise, moments, estimates, colour maps and filters, patterns and the supersampled reference. No GL, no argparse, no files."""

