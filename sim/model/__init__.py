"""Rotations and the models the sim and the agents build on: manikin, robots, humanoid, articulation."""
