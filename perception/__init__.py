"""Perception: point clouds, shape descriptors, spectra, grasps (later issues)."""
