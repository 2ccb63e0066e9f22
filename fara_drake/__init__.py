"""fara-drake: the Samsung FARA AT2 arm in Drake and the controllers of
"A Novel Model-Free Nonsingular Fixed-Time Sliding Mode Control Method for
Robotic Arm Systems" (A1-A5), ready to run, compare and extend."""

__version__ = "0.1.0"
