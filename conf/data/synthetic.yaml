# The embedded default: a seeded Robobarista-like dataset written in the raw layout.
source: synthetic
