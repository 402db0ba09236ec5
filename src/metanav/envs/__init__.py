"""Environments: the only place that may talk to a simulator (embedded or habitat-sim)."""

from metanav.envs.base import Environment

__all__ = ["Environment"]
