"""Operator and agent-author tools behind the ``robots``, ``plan``, ``plot`` and ``view`` commands.

Each module does one job (trajectory files, plots, the offline viewer) and imports its heavy
dependency (numpy, matplotlib, pinocchio) only where it is used, so the CLI stays fast.
"""
