"""Analysis of a run: the mission summary and the report."""
