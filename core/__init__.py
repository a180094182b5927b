"""ardoise: a deterministic multi-agent co-simulation on a zenoh blackboard."""

__version__ = "0.1.0"
