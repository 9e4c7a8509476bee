"""Perception backends: percept -> hand and object representations."""
