"""The independent fleet family in MuJoCo (``-m slow``): no contact, no entry, ever.

``tests/families/independent_fleet_family.py`` was written by an engineer who saw only the
docs and the format (``tests/families/README.md``). Its first scenes of seed 0: the
refusal class is refused, every other accepted scene runs with no robot-robot or
robot-obstacle contact (MuJoCo's contact list) and no controlled point inside a ``W_i`` or
another robot's disc; the negative controls (``avoidance = false``) collide, so the check
can fail. Liveness (``stuck``, ``not patrolling``) is reported, not asserted (the full
family's figures: ``python -m bench.fleet family``, the README).
"""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.fleets.run import run_fleet_scenario
from patrolnav_mj.fleets.validation import validated_fleet

FAMILY = Path(__file__).resolve().parent / "families" / "independent_fleet_family.py"
COUNT = 40


def scenes() -> list[str]:
    spec = importlib.util.spec_from_file_location("independent_fleet_family", FAMILY)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.generate(0, COUNT))


@pytest.mark.slow
def test_the_independent_family_never_touches() -> None:
    unsafe, controls = [], []
    for text in scenes():
        document = tomllib.loads(text)
        kind = str(document["description"]).split(" ")[0].removeprefix("class=")
        try:
            fleet = validated_fleet(pn.scenario(text), source=document["name"])
        except InputError:
            continue
        assert kind != "refuse", f"{document['name']}: accepted"
        result = run_fleet_scenario(fleet)
        touched = result.pair_contacts or any(m.contact_steps for m in result.robots)
        entered = any(o.name in ("collision", "entered W_i") for o in result.outcomes)
        if kind == "negative-control":
            controls.append(bool(touched or entered))
        elif touched or entered:
            unsafe.append(f"{document['name']}: {result.outcome.message}")
    assert unsafe == []
    assert controls and any(controls), "the negative controls must collide"
