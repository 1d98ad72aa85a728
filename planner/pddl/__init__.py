"""PDDL: the immutable model, parsing with the ``pddl`` library, and semantic validation."""
