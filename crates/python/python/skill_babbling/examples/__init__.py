"""Example scripts of the ``skill_babbling`` package, run as ``python -m
skill_babbling.examples.NAME``."""
