"""Tree factories for the executive."""
