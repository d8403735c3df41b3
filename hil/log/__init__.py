"""The run log: MCAP written by a third bus node, read back, and replayed."""
