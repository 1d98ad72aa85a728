"""Shape: synthetic training data, descriptors and the learned shape-fitness models."""
