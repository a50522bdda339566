"""The experiment's bar plots tell every system apart."""

from __future__ import annotations

from ctxnav.adapt.systems import system_label
from ctxnav.experiments.experiment import ALL_SYSTEMS
from ctxnav.experiments.plot import COLORS


def test_every_system_of_an_experiment_has_its_own_colour():
    labels = [system_label(s) for s in ALL_SYSTEMS]
    assert set(labels) <= set(COLORS)  # a system without a colour would take matplotlib's next, a repeat
    assert len({COLORS[label] for label in labels}) == len(labels)
