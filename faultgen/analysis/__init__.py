"""Signal analysis: time and envelope features, the fast kurtogram."""
