"""Many runs from one spec: parameter sweeps, the shipped robustness studies, the
real-world study, and their plots."""
