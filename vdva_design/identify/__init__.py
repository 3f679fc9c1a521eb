"""From a flight log to a design: read a PX4 ULog, estimate the disturbances, write a CONFIG."""
