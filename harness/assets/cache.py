"""Where the asset cache lives on disk: one root for targets, occluder parts, decompositions and the robot.

Its own module because the generators (targets, occluders) and the library that fronts them all
write under it; none of them should import another to find it.
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV_VAR = "ENVAWARE_CACHE"
"""The environment variable that moves the cache (for a read-only home or a shared disk)."""


def cache_root() -> Path:
    """Root of the on-disk asset cache: ``$ENVAWARE_CACHE``, else ``~/.cache/envaware``."""
    env = os.environ.get(CACHE_ENV_VAR)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "envaware"
