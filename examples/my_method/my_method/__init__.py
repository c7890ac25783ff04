"""A template method plugin for envaware-bench (see docs/ADDING_A_METHOD.md of the harness)."""
