"""Affordance methods compared by the harness; see ``methods.registry`` for the table."""
