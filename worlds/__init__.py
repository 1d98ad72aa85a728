"""Simulated worlds: scenarios, PyBullet tabletop, sensors (later issues)."""
