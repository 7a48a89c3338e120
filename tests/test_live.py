"""The live view's title counts contacts the way everything else does (issue 24): disk-disk contacts are
``space.contacts.n_contacts`` = measure's ``n_contacts`` (the N_C of Z = 2 N_C / N), wall contacts are
named apart, and no sum of the two is printed as "contacts"."""

from __future__ import annotations

import re

import numpy as np

import jamkit
from jamkit.live import LiveView
from jamkit.plot import contact_summary


def _one_pair_five_at_the_wall() -> jamkit.Packing:
    """Two disks overlapping at the centre (one disk-disk contact) and five pressed 0.05 d_S into a wall of
    radius 3, 72 degrees apart (3 d_S from each other: no contact among them): 1 + 5 contacts."""
    ang = np.deg2rad(72.0 * np.arange(5))
    ring = 2.55 * np.column_stack((np.cos(ang), np.sin(ang)))
    pos = np.vstack(([[-0.45, 0.0], [0.45, 0.0]], ring))
    return jamkit.Packing(pos, [0.5] * 7, boundary=jamkit.CircularWall(radius=3.0))


def _counts(text: str) -> tuple[int, int]:
    m = re.search(r"(\d+) disk–disk \+ (\d+) wall contacts", text)
    assert m, f"no disk-disk and wall contact counts in {text!r}"
    return int(m.group(1)), int(m.group(2))


def test_live_view_title_counts_contacts_as_measure_does():
    space = jamkit.Space(_one_pair_five_at_the_wall(), kernel="numpy")
    m = jamkit.measure(space.packing)
    assert (space.contacts.n_contacts, m["n_contacts"], m["n_wall_contacts"]) == (1, 1, 5)
    view = LiveView(space, figsize=(4, 3), dpi=30)
    view.update()
    title = view.ax.get_title()
    assert _counts(title) == (space.contacts.n_contacts, m["n_wall_contacts"]) == (1, 5)
    assert not re.search(r"contacts = 6|\b6 contacts", title)


def test_contact_summary_is_measures_count():
    p = _one_pair_five_at_the_wall()
    m = jamkit.measure(p)
    assert _counts(contact_summary(jamkit.contacts(p))) == (m["n_contacts"], m["n_wall_contacts"])
