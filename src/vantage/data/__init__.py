"""Demonstration datasets in robomimic's HDF5 format: record, re-render at a viewpoint, merge, import."""
