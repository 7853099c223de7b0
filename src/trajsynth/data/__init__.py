"""Data layer: raw Robobarista layout (read and write), synthetic generator, importers, preprocessing."""
