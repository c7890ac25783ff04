"""envaware-bench: a benchmark harness for environment-aware affordance under occlusion."""

__version__ = "0.1.0"
