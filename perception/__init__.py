"""Perception: point clouds, segmentation, shape descriptors and fitness, spectra, grasps.

Families live in subpackages: :mod:`~toolsmith.perception.shape`,
:mod:`~toolsmith.perception.material` and :mod:`~toolsmith.perception.io` (file formats).
"""
