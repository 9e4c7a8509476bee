"""Feature functions the learner chooses among (intersection groups, centre distances)."""
