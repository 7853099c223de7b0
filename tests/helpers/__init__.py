"""Helpers shared by the tests: hand-made inputs whose scores are known by hand."""
