"""The physical manikin: engine, world, configuration, dynamics, control, constraints, LCP, guides, retargeting."""
