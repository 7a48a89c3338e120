"""Relaxation methods as objects (issue 22, item 1): Fire, Damped and LBFGS carry and validate their own
options, run themselves, and are found by name in METHODS; relax still takes a name with the old keywords.

Each test names the defect it is for.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.errors import InputError
from jamkit.protocols import scale_container
from jamkit.relax import LBFGS, METHODS, Damped, Fire, RelaxMethod, method_from_name, relax
from jamkit.relax.outcome import MethodOutcome


@pytest.fixture(scope="module")
def small():
    return scale_container(scenarios.dense(60, 0.86, seed=2), 0.995)


def _same(a, b):
    (qa, ra), (qb, rb) = a, b
    assert (ra.method, ra.steps, ra.reason, ra.residual) == (rb.method, rb.steps, rb.reason, rb.residual)
    assert np.array_equal(qa.positions, qb.positions)


def test_the_registry_names_each_class_by_its_own_name():
    """Defect caught: a registry key that differs from the name the method reports (RelaxReport.method,
    the CLI's choice and the report would disagree)."""
    assert set(METHODS) == {"fire", "damped", "lbfgs"}
    for name, cls in METHODS.items():
        assert cls.name == name and issubclass(cls, RelaxMethod)
        assert dataclasses.is_dataclass(cls)


@pytest.mark.parametrize("name, options, obj", [
    ("damped", dict(damping="viscous", damping_strength=0.2), Damped(damping="viscous", strength=0.2)),
    ("damped", dict(damping="none", dt_max=0.2), Damped(damping="none", dt_max=0.2)),
    ("fire", dict(dt_max=0.3, check_dt=False), Fire(dt_max=0.3, check_dt=False)),
])
def test_a_name_with_the_old_keywords_builds_the_object(small, name, options, obj):
    """relax(p, 'damped', damping=..., damping_strength=...) relaxes exactly as relax(p, Damped(...)).
    Defect caught: an old keyword lost on its way into the object (damping_strength not mapped onto
    strength, or dt_max dropped), which leaves the method at its default: a different trajectory."""
    a = relax(small, name, kernel="numpy", max_steps=400, on_limit="flag", **options)
    b = relax(small, obj, kernel="numpy", max_steps=400, on_limit="flag")
    _same(a, b)
    default = relax(small, name, kernel="numpy", max_steps=400, on_limit="flag")
    assert (default[1].steps, default[1].residual) != (a[1].steps, a[1].residual)  # the options matter here


def test_options_a_method_does_not_have_are_refused_in_a_sentence():
    """Defect caught: an option silently ignored (Fire given a damping, L-BFGS a time step)."""
    with pytest.raises(InputError, match=r"'fire' has no option damping; its options are newton, dt_max, check_dt"):
        method_from_name("fire", damping="viscous")
    with pytest.raises(InputError, match=r"'lbfgs' has no option dt_max; it has no options"):
        method_from_name("lbfgs", dt_max=0.1)
    with pytest.raises(InputError, match="unknown relaxation method 'sgd'; choose one of fire, damped, lbfgs"):
        method_from_name("sgd")
    p = scenarios.dense(20, 0.8, seed=1)
    with pytest.raises(InputError, match="'fire' has no option damping"):
        relax(p, "fire", damping="viscous", kernel="numpy")
    with pytest.raises(InputError, match="'damped' has no option newton"):
        relax(p, Damped(), newton=False, kernel="numpy")
    with pytest.raises(InputError, match="unknown relaxation method"):
        relax(p, 3, kernel="numpy")


def test_the_protocols_check_dt_is_no_option_l_bfgs_lacks(small):
    """The protocols pass check_dt to every method by its old keyword; L-BFGS has no time step and runs
    as without it. Defect caught: the compatibility path refusing it (nonaffine L-BFGS runs would stop)."""
    a = relax(small, "lbfgs", kernel="numpy", check_dt=False, on_limit="flag", max_steps=50)
    b = relax(small, LBFGS(), kernel="numpy", on_limit="flag", max_steps=50)
    _same(a, b)


@pytest.mark.parametrize("build, message", [
    (lambda: Fire(dt_max=-1.0), "dt_max must be a positive finite number"),
    (lambda: Fire(dt_max="fast"), "dt_max must be a positive number"),
    (lambda: Fire(newton="yes"), "newton must be true or false"),
    (lambda: Damped(check_dt=None), "check_dt must be true or false"),
    (lambda: Damped(damping="cundall"), "damping must be 'local', 'viscous' or 'none'"),
    (lambda: Damped(strength=1.0), r"Cundall local damping must be in \[0, 1\)"),
    (lambda: Damped(damping="viscous", strength=-0.5), "damping strength must be a finite number >= 0"),
    (lambda: Damped(damping="viscous", strength=math.nan), "damping strength must be a finite number >= 0"),
])
def test_bad_options_are_refused_when_the_method_is_built(build, message):
    """Defect caught: a bad option accepted until the run meets it (or never: a negative viscous rate
    would pump energy in)."""
    with pytest.raises(InputError, match=message):
        build()


def test_methods_are_frozen_and_compare_by_their_options():
    """Defect caught: a mutable method shared as a default and changed by one caller for all."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        Fire().dt_max = 0.1
    assert Damped(damping="none") == method_from_name("damped", damping="none") != Damped()


def test_fire_without_newton_never_attempts_it(monkeypatch, small):
    """Fire(newton=False) runs no Newton finish even where Fire() would (attempts made early and at any
    residual here). Defect caught: Fire.run passing newton=True whatever its option."""
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 5)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", 0)  # every due attempt made (no look-ahead)
    monkeypatch.setattr(C, "NEWTON_SWITCH", math.inf)
    _, with_newton = relax(small, Fire(), kernel="numpy")
    _, without = relax(small, Fire(newton=False), kernel="numpy")
    assert with_newton.newton_iterations > 0 and without.newton_iterations == 0


def test_a_new_method_needs_no_change_to_relax(small):
    """relax runs any RelaxMethod it is given: a method is its class (and a registry line for its name).
    Defect caught: a dispatch chain in relax on the method's name or class."""

    @dataclasses.dataclass(frozen=True)
    class Nothing(RelaxMethod):
        name = "nothing"

        def run(self, packing, tol, kernel, max_steps):
            out = LBFGS().run(packing, tol, kernel, 1)
            return MethodOutcome(out.system, "max_steps", 0, out.residual, out.stats)

    _, rep = relax(small, Nothing(), kernel="numpy", on_limit="flag")
    assert (rep.method, rep.steps, rep.reason, rep.converged) == ("nothing", 0, "max_steps", False)


def test_the_top_level_exports_the_methods():
    """Defect caught: a method class reachable only from jamkit.relax."""
    assert (jamkit.Fire, jamkit.Damped, jamkit.LBFGS, jamkit.METHODS, jamkit.method_from_name) == (
        Fire, Damped, LBFGS, METHODS, method_from_name)
