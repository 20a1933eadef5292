"""The default vehicle reproduces the real car's published figures within 15 %."""

import pytest

from emsbench.bench.real_car import TARGETS, validate_vehicle


@pytest.fixture(scope="module")
def rows():
    return {r.key: r for r in validate_vehicle("spa_t8")}


@pytest.mark.parametrize("key", sorted(TARGETS))
def test_within_15_percent_of_published(rows, key):
    row = rows[key]
    assert abs(row.deviation_pct) <= 15.0, f"{key}: model {row.model:.2f} vs published {row.target:.2f}"
