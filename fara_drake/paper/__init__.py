"""What the paper states, as code: its published numbers (Tables 2-5) and its fixed-time
systems with their settling-time bounds (Lemmas 1-2, Theorem 1, eqs 25, 43, 44)."""
