"""The launch-file and physics schemas, their ranges, the YAML loader with line numbers (the floor just above bus/)."""
