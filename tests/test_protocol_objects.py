"""Protocols as objects (issue 22): the registry, each protocol's resume rule and typed jamming point,
a protocol object honoured by compress, the bound on log-spaced grids, and states.csv's reader below
the run machinery. Each test names the defect it catches."""

from __future__ import annotations

import math

import pytest

from jamkit.errors import InputError
from jamkit.protocols import (
    MAX_RUN_STATES,
    PROTOCOLS,
    Affine,
    AffineFixed,
    FixedSteps,
    JammingKind,
    LogSteps,
    NonAffine,
    Protocol,
    RunJamming,
    compress,
    log_densities,
    protocol_of,
)
from jamkit.runs import RunParams
from jamkit.scenarios import loose


def test_the_registry_holds_protocol_classes_under_the_names_run_params_accepts():
    # Defect: a registry of strings again (or a class missing), so RunParams accepts a name that has no
    # protocol object behind it.
    assert list(PROTOCOLS) == ["nonaffine", "affine", "affine-fixed"]
    for name, cls in PROTOCOLS.items():
        assert issubclass(cls, Protocol)
        assert type(protocol_of(RunParams(protocol=name))) is cls
    log = protocol_of(RunParams(log_steps=3))
    assert isinstance(log, LogSteps) and log.per_decade == 3


@pytest.mark.parametrize("options,replays", [
    ({}, False),
    ({"adaptive": True}, True),                 # the fine walk's target lives inside the compression
    ({"protocol": "affine"}, False),
    ({"protocol": "affine-fixed"}, True),       # the start's contact set lives inside the compression
    ({"log_steps": 2}, True),                   # not shown memoryless: replayed
    ({"mu": 0.5, "d_rho": 0.01, "save_every": 3, "rescale_positions": True}, False),
])
def test_each_protocol_says_whether_a_resume_replays(options, replays):
    # Defect: AffineFixed inheriting Affine's rule (a resume that loses the contact set and drifts), or
    # log steps counted memoryless. The bytes of such resumes are held in tests/test_kill_resume.py.
    par = RunParams(**options)
    assert protocol_of(par).resumes_from_any_state(par) is not replays


def test_a_protocol_object_is_honoured_by_compress():
    # Defect: compress reading its protocol by name only, so a protocol object's own schedule and step
    # are ignored (a new protocol would need an elif in the loop again).
    class HalfSteps(NonAffine):
        def schedule(self, packing, rho_end, d_rho, **_):
            return FixedSteps(d_rho / 2)

    p = loose(20, seed=1)
    states = list(compress(p, p.rho_v + 0.04, 0.02, protocol=HalfSteps(), kernel="numpy"))
    assert [round(s.d_rho, 12) for s in states[1:]] == [0.01] * 4
    affine = list(compress(p, p.rho_v + 0.04, 0.02, protocol=Affine(), kernel="numpy"))
    assert all(s.relax_report is None for s in affine)  # the affine step never relaxes


def test_an_unknown_protocol_name_is_refused_in_a_sentence():
    with pytest.raises(InputError, match="unknown protocol 'shear'; choose one of nonaffine, affine, affine-fixed"):
        compress(loose(10, seed=1), 0.5, 0.05, protocol="shear")


_ROW = {"rho_v": 0.84, "z": 3.9, "z_no_rattlers": 4.1, "p_star": 2e-4}


def test_the_typed_jamming_points_record_the_keys_run_json_always_had():
    # Defect: a kind's record with a key renamed or lost on the way to the typed result (run.json's
    # JSON must stay the same; the golden runs hold refined, affine_start and pressure-targeted).
    start = RunJamming.start_jammed(_ROW, "n").as_record()
    assert start == {"kind": "at_or_below_start", "rho_vc": None, "rho_vc_upper_bound": 0.84, "p_star_start": 2e-4,
                     "z_c": None, "z_c_no_rattlers": None, "note": "n"}
    given = RunJamming.at_start(JammingKind.GIVEN_START, _ROW, "g").as_record()
    assert given == {"kind": "given_start", "rho_vc": 0.84, "p_star": 2e-4, "z_c": 3.9, "z_c_no_rattlers": 4.1,
                     "note": "g"}
    lower = {"rho_v": 0.82, "z": 0.0, "z_no_rattlers": 0.0, "p_star": 0.0}
    bracketed = RunJamming.from_bracket([lower, _ROW], 1, (6, 7)).as_record()
    assert bracketed == {"kind": "bracketed", "rho_vc": pytest.approx(0.83), "rho_packing": 0.84, "z_c": 3.9,
                         "z_c_no_rattlers": 4.1, "p_star": 2e-4, "bracket": [0.82, 0.84], "bracket_states": [6, 7]}


@pytest.mark.parametrize("cls,kind", [(Affine, "affine_start"), (AffineFixed, "affine_start"),
                                      (LogSteps, "pressure-targeted")])
def test_a_start_defined_jamming_point_is_the_first_state(cls, kind):
    # Defect: a protocol's jamming point read from another row than the start it prepared.
    proto = cls(2) if cls is LogSteps else cls()
    rows = [_ROW, {**_ROW, "rho_v": 0.86, "p_star": 5e-4}]
    jp = proto.jamming(RunParams(), rows, None, refine=lambda: pytest.fail("no refinement here"))
    assert jp.kind.value == kind and jp.rho_vc == 0.84 and jp.p_star == 2e-4


def test_log_densities_refuses_a_grid_larger_than_a_run_may_hold():
    # Defect: log_densities called directly with a mistyped count builds the whole grid (1e9 per decade
    # asked for 33.9 GiB) before anything refuses it. 30 000 per decade over 4.8 decades is 144k points.
    with pytest.raises(InputError, match=f"more than the {MAX_RUN_STATES} a run may hold"):
        log_densities(0.84, 0.9, 30_000, 0.84)
    grid = log_densities(0.84, 0.9, 20_000, 0.84)  # 95.6k points: within the bound
    assert MAX_RUN_STATES * 0.9 < grid.size <= MAX_RUN_STATES and math.isclose(grid[-1], 0.9)


@pytest.mark.parametrize("options", [{"protocol": "affine"}, {"protocol": "affine-fixed"}, {"adaptive": True}])
def test_log_steps_are_refused_where_the_protocol_does_not_take_them(options):
    # Defect: an affine run with log_steps accepted, then run as the non-affine LogSteps protocol (the
    # affine protocol silently replaced), or a grid mixed with the adaptive rule.
    with pytest.raises(InputError, match="log_steps works with the nonaffine protocol and without adaptive"):
        RunParams(log_steps=2, **options)
    assert PROTOCOLS["nonaffine"].takes_log_steps and not Affine.takes_log_steps
