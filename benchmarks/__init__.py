"""Benchmarks (`make bench`): each module's main() prints its figures and a baseline ratio."""
