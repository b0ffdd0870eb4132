"""A force is named in a few places (simulate.params.FORCE_NAMES: the switches; phases.FORCE_LEDGER:
the ledger names; each SegmentSpec's forces; phases.force_terms: the functions; fused_rhs: the fused
right-hand sides, held to force_terms by test_sim_fused.py; the CLI's --disable choices, derived
from FORCE_NAMES). These tests hold the lists to each other, so a force added in one place and
forgotten in another fails here, naming the list.
"""

from __future__ import annotations

import pytest

from simulate.params import FORCE_NAMES, ImpactParams
from simulate.phases import FORCE_LEDGER, SEGMENTS, build_setup, force_terms


def test_every_switch_switches_a_ledger_force_and_every_ledger_force_has_a_switch() -> None:
    assert set(FORCE_LEDGER.values()) == set(FORCE_NAMES)


def test_every_segment_names_only_ledger_forces_and_every_ledger_force_acts_somewhere() -> None:
    used = {force for spec in SEGMENTS.values() for force in spec.forces}
    assert used <= set(FORCE_LEDGER), sorted(used - set(FORCE_LEDGER))
    assert used == set(FORCE_LEDGER), sorted(set(FORCE_LEDGER) - used)


@pytest.mark.parametrize("layer_m", [0.0, 200e-6])
def test_force_terms_give_exactly_the_segments_forces(layer_m: float) -> None:
    setup = build_setup(ImpactParams.paper_default().replace(layer_thickness_m=layer_m))
    names = [n for n in SEGMENTS if n.startswith("dry")] if setup.dry else [
        n for n in SEGMENTS if not n.startswith("dry")]
    for name in names:
        spec = SEGMENTS[name]
        assert set(force_terms(setup, spec)) == set(spec.forces), name


def test_a_disabled_force_leaves_every_segment() -> None:
    for switch in FORCE_NAMES:
        setup = build_setup(ImpactParams.paper_default().replace(disabled_forces=frozenset({switch})))
        off = {ledger for ledger, s in FORCE_LEDGER.items() if s == switch}
        for name, spec in SEGMENTS.items():
            if name.startswith("dry"):
                continue
            assert not off & set(force_terms(setup, spec)), (switch, name)


def test_the_cli_offers_every_switch() -> None:
    from click.testing import CliRunner

    from restitution.cli import main

    help_text = CliRunner().invoke(main, ["simulate", "--help"], terminal_width=200).output
    missing = [name for name in FORCE_NAMES if name not in help_text]
    assert not missing
