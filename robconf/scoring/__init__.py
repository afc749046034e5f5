"""Scoring: the task-spec language, observations, shapes, flows, confidence, the online scorer (docs/method.md §4)."""
