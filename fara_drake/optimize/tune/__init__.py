"""`fara-drake tune`: gains on Optuna, the same budget of closed-loop trials per method."""
