"""envaware-bench: a benchmark harness for environment-aware affordance under occlusion."""

import warnings

# SAPIEN warns on import that it falls back to its own Vulkan loader; the harness never renders
# (the camera ray-casts), so the warning says nothing to a user of any command.
warnings.filterwarnings("ignore", message="Failed to find system libvulkan")

__version__ = "0.1.0"
