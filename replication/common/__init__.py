"""Layer 0, beneath everything: writing files safely (atomic, never over a user's data) and turning
SIGTERM into Ctrl-C. Knows nothing of the paper."""
