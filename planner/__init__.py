"""Feature Guided Search planner: PDDL parsing, grounding, search, heuristics, feature scores."""
