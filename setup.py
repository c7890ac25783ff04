"""Build step that puts the shipped scenarios and checkpoints into the wheel.

Everything else about the package is in pyproject.toml. setuptools packages only files inside a
package folder, and scenarios/ and checkpoints/ live at the top of the repository (their one
copy: commands, tests and docs name them there), so the wheel's build copies them into
``harness/_shipped/`` where :mod:`harness.shipped` finds them when no checkout is around.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHIPPED = {"scenarios": ("*.yaml",), "checkpoints": ("*.pt", "README.md")}
"""Top-level folder -> the files of it that the wheel carries."""


class BuildWithShipped(build_py):
    """build_py, then the shipped folders copied into the built ``harness`` package."""

    def run(self) -> None:
        super().run()
        here = Path(__file__).resolve().parent
        for folder, patterns in SHIPPED.items():
            target = Path(self.build_lib) / "harness" / "_shipped" / folder
            target.mkdir(parents=True, exist_ok=True)
            for pattern in patterns:
                for path in sorted((here / folder).glob(pattern)):
                    shutil.copy2(path, target / path.name)


setup(cmdclass={"build_py": BuildWithShipped})
