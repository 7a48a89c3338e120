"""Doctest names: the Space's methods live in mixin modules (jamkit.membership, jamkit.collisions,
jamkit.soft.stepping) but are documented as the Space's, so their examples may name ``Space``."""

import pytest


@pytest.fixture(autouse=True)
def _space_in_doctests(doctest_namespace):
    import jamkit

    doctest_namespace["Space"] = jamkit.Space
