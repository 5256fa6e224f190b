"""The paper's Table I protocol (section V-D): task sets, trials,
calibration, the run and its tables."""
