"""Per-particle arrays and per-contact history."""
