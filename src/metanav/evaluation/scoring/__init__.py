"""Scoring of the evaluation: metrics, statistics and reports of run records (see metanav.evaluation)."""
