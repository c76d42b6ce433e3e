"""Real recordings (CWRU, MFPT): importers into faultgen's row schema."""
