"""The outcome reports: scenario and physics reports, plots, measures."""
