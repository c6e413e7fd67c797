"""The NumPy reference engine is an independent oracle: it shares no code with the compiled
path, and where the two define the same quantity independently, they agree."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import PACKAGE, imports_of
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmnav as sn
from swarmnav.engine import reference
from swarmnav.method import selection, selection_compiled

COMPILED_PATH = {
    "swarmnav.method.law_compiled",
    "swarmnav.method.selection_compiled",
    "swarmnav.method.connectivity",
    "swarmnav.method.guarantees",
    "swarmnav.engine.loop",
    "swarmnav.engine.driver",
    "swarmnav.engine.storage",
    "swarmnav.util.grid",
}
REFERENCE_PATH = {
    "engine/reference.py": COMPILED_PATH | {"swarmnav.method.parameters"},
    "method/law.py": COMPILED_PATH,
    "method/selection.py": COMPILED_PATH,
    "method/controller.py": COMPILED_PATH,
}


@pytest.mark.parametrize("module", sorted(REFERENCE_PATH))
def test_reference_path_imports_nothing_of_the_compiled_path(module):
    shared = imports_of(PACKAGE / module) & REFERENCE_PATH[module]
    assert not shared, f"{module} imports {sorted(shared)}"


@settings(max_examples=300, deadline=None)
@given(
    seed=st.integers(0, 2**63 - 1),
    follower=st.integers(0, 10**7),
    candidate=st.integers(0, 10**7),
)
def test_plain_and_compiled_tie_keys_agree(seed, follower, candidate):
    assert selection.tie_key(seed, follower, candidate) == int(
        selection_compiled.tie_key(seed, follower, candidate)
    )


@pytest.mark.parametrize("seed", range(5))
def test_reference_gains_and_bound_agree_with_the_parameters_module(seed):
    followers = sn.random_followers(40, seed=seed)
    scenario = sn.load_scenario("paper").with_changes(followers=tuple(followers))
    own = reference._swarm(scenario)
    for i, f in enumerate(followers, start=1):
        g = f.gains
        assert own.a[i] == pytest.approx(g.a, rel=1e-14)
        assert own.a_inner[i] == pytest.approx(g.a_inner, rel=1e-14)
        assert own.l[i] == pytest.approx(g.l, rel=1e-14)
    assert own.bound == pytest.approx(sn.leader_speed_bound(followers), rel=1e-14)
    assert np.isnan(own.a[0])
