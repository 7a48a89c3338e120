"""The package's public face (issue 10, item 6): the top level exports the core layer and nothing else,
every other module is a submodule reached by name, and the two container operations of the protocols
do what their names say.

Each test names the defect it is for; each was planted once and seen to fail.
"""

from __future__ import annotations

import importlib
import math
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jamkit
from jamkit.protocols import scale_container, squeeze_to
from jamkit.scenarios import loose

#: The core layer as issue 10 lists it (engine, scenes, solver, protocols, measures, teaching facade,
#: load/save, errors; the relaxation methods and their registry since issue 22). Written out here, not read
#: from the package: this list is the contract.
CORE = {
    "Packing", "CircularWall", "PeriodicBox", "LinearContact",
    "bidisperse_radii", "random_loose_packing", "random_overlapping_packing",
    "relax", "RelaxReport", "Fire", "Damped", "LBFGS", "METHODS", "method_from_name",
    "compress", "CompressionState", "find_jamming_point", "JammingPoint",
    "measure", "MEASURE_KEYS", "contacts", "rattlers", "stress_tensor", "packing_fraction", "bulk_modulus",
    "Space", "Body", "Circle", "Segment", "Poly", "Arbiter", "Vec2d", "SpaceDebugColor", "moment_for_circle",
    "moment_for_segment",
    "load_packing", "save_packing",
    "JamkitError", "InputError", "InstabilityError", "ConvergenceError", "RunDirectoryError",
}
PACKAGE_DIR = Path(jamkit.__file__).resolve().parent


def test_all_is_exactly_the_core_list():
    # Defect: a layer re-exported again (`from .runs import run_compression` back in __init__).
    assert len(jamkit.__all__) == len(set(jamkit.__all__)), "a name is listed twice in jamkit.__all__"
    assert set(jamkit.__all__) == CORE


def test_the_docstring_lists_every_exported_name():
    # Defect: an export added to __all__ but not to the layer table of the docstring (or the reverse).
    doc = jamkit.__doc__[jamkit.__doc__.index("The layers"):jamkit.__doc__.index("The errors of")]
    bracketed = {name.strip() for group in re.findall(r"\[([^\]]*)\]", doc) for name in group.split(",")}
    bracketed.discard("none")
    errors = {name for name in CORE if name.endswith("Error")}  # the docstring names their module instead
    assert bracketed == CORE - errors
    assert ":class:`JamkitError`" in jamkit.__doc__ and ":mod:`jamkit.errors`" in jamkit.__doc__


@pytest.mark.parametrize("name", sorted(CORE))
def test_each_core_name_resolves_to_its_defining_object(name):
    # Defect: a top-level name bound to something else than the object its module defines (a stale
    # alias, a shadowing import).
    obj = getattr(jamkit, name)
    if name == "MEASURE_KEYS":
        assert obj is importlib.import_module("jamkit.measure").MEASURE_KEYS
        return
    home = importlib.import_module(obj.__module__)
    assert obj.__module__.startswith("jamkit.") and getattr(home, name) is obj


def test_nothing_else_is_public_at_the_top_level():
    # Defect: a removed export left imported (`from .io import write_xyz` without it in __all__).
    submodules = {m.name for m in pkgutil.iter_modules(jamkit.__path__)}
    public = {n for n in dir(jamkit) if not n.startswith("_")}
    assert CORE <= public
    assert {n for n in public - CORE if n not in submodules} == set()  # relax and measure: the functions
    for gone in ("write_xyz", "run_compression", "contact_events", "damping_ratio_from_restitution", "scene"):
        assert not hasattr(jamkit, gone), gone


def test_import_jamkit_loads_the_core_only():
    # Defect: the package face importing an upper layer (runs, plot) and, with it, matplotlib. A fresh
    # interpreter, since this one has loaded everything already.
    code = ("import sys, jamkit; print(sorted(m for m in ('matplotlib', 'jamkit.runs', 'jamkit.plot', "
            "'jamkit.crosscheck', 'jamkit.cli', 'jamkit.theory_check') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_import_jamkit_defers_scipy_and_the_teaching_facade():
    # Defect: an eager import at module level of scipy's sparse, spatial or optimize modules (0.1-0.4 s
    # each) or of the teaching facade; every subprocess that imports jamkit would pay it again. Then the
    # lazy names load on first use, from their own modules.
    code = ("import sys, jamkit; print(sorted(m for m in ('scipy.sparse', 'scipy.spatial', 'scipy.optimize', "
            "'jamkit.space', 'jamkit.bodies', 'jamkit.protocols', 'jamkit.scenarios', 'jamkit.io') "
            "if m in sys.modules)); from jamkit import Space, compress; "
            "print(Space.__module__, compress.__module__, 'jamkit.space' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "jamkit.space jamkit.protocols.kinds True"]


def test_every_submodule_is_reached_by_name_from_this_package():
    # Defect: a module listed where it no longer exists (`jamkit.scene` after the merge), or one
    # resolved from another copy of jamkit on the path.
    names = sorted(m.name for m in pkgutil.iter_modules(jamkit.__path__) if not m.name.startswith("_"))
    assert "scenarios" in names and "scene" not in names
    for name in names:
        module = getattr(jamkit, name) if name not in ("relax", "measure") else importlib.import_module(
            f"jamkit.{name}")
        assert module.__name__ == f"jamkit.{name}"
        assert PACKAGE_DIR in Path(module.__file__).resolve().parents
    with pytest.raises(AttributeError, match="no attribute 'no_such_module'"):
        jamkit.no_such_module  # noqa: B018


# --- the two container operations: one protocol step, and an affine squeeze to a density ----------

def test_scale_container_keeps_the_disks_and_scales_the_wall():
    # Defect: the non-affine step moving the disks (or scaling the area by the factor, not its square).
    p = loose(40, seed=3)
    f = 0.995
    q = scale_container(p, f)
    assert np.array_equal(q.positions, p.positions)
    # The area of a disk of radius f R is f^2 pi R^2: four roundings either way, each within 1 ulp.
    assert q.boundary.area == pytest.approx(f * f * math.pi * p.boundary.radius ** 2, rel=8 * np.finfo(float).eps)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_scale_container_moves_the_disks_when_asked_and_always_in_a_periodic_box(boundary):
    # Defect: rescale_positions ignored, or a periodic box left with disks outside its new cell.
    p = loose(40, seed=3, boundary=boundary)
    q = scale_container(p, 0.9, rescale_positions=True)
    np.testing.assert_array_equal(q.positions, 0.9 * p.positions)
    if boundary == "periodic":
        np.testing.assert_array_equal(scale_container(p, 0.9).positions, q.positions)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("rho", [0.3, 0.86, 1.2])
def test_squeeze_to_reaches_the_density_affinely(boundary, rho):
    # Defect: the stretch ratio rho/rho' instead of its square root (the density would be off by the
    # ratio), or positions left in place.
    p = loose(40, seed=5, boundary=boundary)
    q = squeeze_to(p, rho)
    # rho_V = pi sum r^2 / A (Eq. 5) from the radii and the new container: the sum of 40 squares and a
    # few products and a square root, each rounding within 1 ulp (2.2e-16): 1e-13 is far above that
    # and far below the defect's error (a factor rho_0 / rho, 25 % or more here).
    assert math.pi * float(np.sum(p.radii ** 2)) / q.boundary.area == pytest.approx(rho, rel=1e-13)
    ratio = q.positions / p.positions
    assert np.allclose(ratio, ratio.flat[0], rtol=1e-15, atol=0)  # one factor for every coordinate: affine


# --- the theory's registry of derivations --------------------------------------------------------

def test_every_derivation_builder_is_registered_once_and_in_order():
    # Defect: a builder left out of theory.derivations.BUILDERS (Eq. 17 would silently vanish from
    # the report), or a builder that is not cached (records built over and over, identity lost).
    pytest.importorskip("sympy")
    from theory import derivations

    numbers = range(5, 32)  # section 3 of the paper: Eqs. 5-31
    assert [b.__name__ for b in derivations.BUILDERS] == [f"eq{k:02d}" for k in numbers]
    # Building all 27 records takes seconds (test_theory does it); one cheap record shows the caching,
    # cache_info that every builder carries it.
    assert derivations.eq05() is derivations.eq05()
    assert all(hasattr(b, "cache_info") for b in derivations.BUILDERS)
