"""Optuna studies over closed-loop trials: the trial engine shared by gain tuning (`tune/`)
and model calibration (`calibrate/`)."""
