"""Packaging glue pyproject.toml cannot express: ship the top-level conf/ and assets/ folders
inside the package (as loco/_conf and loco/_assets) so a non-editable install finds them."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["loco", "loco.*"]) + ["loco._conf", "loco._assets"],
    package_dir={"loco._conf": "conf", "loco._assets": "assets"},
    package_data={"loco._conf": ["*.yaml", "**/*.yaml"], "loco._assets": ["**/*"]},
)
