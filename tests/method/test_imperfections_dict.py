"""Imperfections read back from the dict of a scenario's tables (as saved with a run)."""

from __future__ import annotations

import json
import math

from swarmnav.method.imperfections import Fault, Imperfections


def test_imperfections_from_their_dict():
    imperfections = Imperfections(
        noise=0.1,
        rate=20.0,
        on_lost_target="hold",
        actuation="second_order",
        time_constant=0.3,
        faults=(Fault(3, 1.5, "vanish"),),
        per_follower={"sensing_delay": (math.nan, 0.2, math.nan)},
    )
    back = Imperfections.from_dict(json.loads(json.dumps(imperfections.as_dict())))
    assert back == imperfections
    assert back.faults == imperfections.faults
    assert back != Imperfections.from_dict({**imperfections.as_dict(), "faults": []})
