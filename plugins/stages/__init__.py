"""Curriculum stages: each builds trees or runs trials and learns from the records."""
