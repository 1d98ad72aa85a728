"""Simulated worlds: scenarios, the PyBullet tabletop, props, camera and spectrometer."""
