"""Run mechanics of the evaluation: the harness, its workers and the run folder (see metanav.evaluation)."""
