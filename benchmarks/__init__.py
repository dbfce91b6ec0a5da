"""Benchmarks of aaco_planner (not installed with the package); see benchmarks/README.md."""
