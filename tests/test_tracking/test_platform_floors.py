"""The floors pyproject.toml states are the versions .ci/run's floors leg installs and tests
(.ci/floors.txt), so a floor cannot be lowered, or a dependency added, without CI trying it."""

from __future__ import annotations

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]


def _floors() -> dict[str, Version]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = list(project["dependencies"])
    for extra in ("parquet", "dask", "test"):
        requirements += project["optional-dependencies"][extra]
    floors = {}
    for text in requirements:
        requirement = Requirement(text)
        lower = [spec.version for spec in requirement.specifier if spec.operator == ">="]
        assert len(lower) == 1, f"{text}: every dependency states one floor (>=)"
        floors[canonicalize_name(requirement.name)] = Version(lower[0])
    return floors


def _pins() -> dict[str, Version]:
    pins = {}
    for line in (ROOT / ".ci" / "floors.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[canonicalize_name(name)] = Version(version)
    return pins


def test_every_floor_is_pinned_for_the_floors_leg_at_that_release() -> None:
    floors, pins = _floors(), _pins()
    assert sorted(floors) == sorted(pins)
    for name, floor in floors.items():
        pin = pins[name]
        # the pin is the floor's first release: 4.12 -> 4.12.0.88, 2.0 -> 2.0.0, 3.8.4 -> 3.8.4
        assert pin >= floor and pin.release[:len(floor.release)] == floor.release, (name, floor, pin)
