"""Ships scenarios/ and ssp/ inside the package (crane_cosim/shipped/) when building a wheel.

The metadata is in pyproject.toml; this only adds the data folders that live at the
repository root, so that ``pip install .`` gives a package that runs from any folder.
"""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildPyWithShippedData(build_py):
    def run(self):
        super().run()
        target = Path(self.build_lib) / "crane_cosim" / "shipped"
        for name in ("scenarios", "ssp"):
            shutil.rmtree(target / name, ignore_errors=True)
            shutil.copytree(HERE / name, target / name,
                            ignore=shutil.ignore_patterns("__pycache__", ".*"))


setup(cmdclass={"build_py": BuildPyWithShippedData})
