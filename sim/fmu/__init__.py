"""FMUs as plant dynamics: the slave, the plant, its worker process, inputs and launch-file checks."""
