"""Search algorithms over grounded STRIPS tasks."""
