"""The calibration study that chooses the default reading (docs/results/calibration/)."""
