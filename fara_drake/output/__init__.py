"""What a run leaves behind: atomically written files, figures, Meshcat recordings."""
