"""Predict the next quasi-static state before relaxing it: fewer FIRE steps per compression step.

A non-affine compression step shrinks the container and relaxes. Started from the old positions, FIRE
must propagate the wall's push through the whole packing, which costs ~N^0.65 steps. A predictor moves
the disks close to the new minimum first; FIRE then only finishes. Two predictors:

* ``"linear"`` (frictionless only): one Newton step of the elastic energy with the stiffness of the
  current contact network,

  .. math:: (K + \\delta I)\\, \\Delta x = F(x), \\qquad x \\to x + \\Delta x,

  with K = sum over contacts of k_n n n^T (disk-disk blocks +K on ii, jj, -K on ij; disk-wall k_nw w w^T),
  solved once with scipy.sparse (SuperLU). The geometric term -(f / |x|) (I - n n^T) of the true Hessian
  is left out: it is smaller than k_n n n^T by the reduced overlap u/D, and it makes K indefinite for
  disks held by one or two contacts, where a Newton step would climb to a saddle. The shift
  delta = LINEAR_SHIFT k_n keeps the solve defined on rattlers and on the rigid rotation in a circular
  wall (zero modes whose force is zero up to the previous relaxation's residual).
* ``"extrapolate"`` (any law): the previous step's non-affine displacement, scaled by the ratio of the
  density increments. Frictional springs are loaded with the predicted displacement exactly as one
  integrator step would load them (the kernel's own spring update), so the prediction is a quasi-static
  increment, not a jump that forgets the tangential load.

Either prediction is *accepted* only when it lowers the elastic energy (halving the step up to
``MAX_HALVINGS`` times); otherwise the shrunk packing is returned unchanged. The static state is still
the one FIRE reaches to its tolerance where the minimum is unique: a predictor only changes where the
relaxation starts (tests/test_predict.py holds the reached state to the tolerance's own distance to the
minimum). Near jamming, where a step opens and closes contacts, a different start can end in a
different minimum; benchmarks/README.md measures how often and how far, and why predictors are opt-in.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from .errors import InputError
from .neighbors import contact_pairs
from .packing import Packing
from .system import System

__all__ = ["PREDICTORS", "Prediction", "stiffness_matrix", "predict_linear", "predict_extrapolate",
           "elastic_forces"]

PREDICTORS = ("linear", "extrapolate", "none")

#: Shift delta / k_n of the linear-response solve (dimensionless). Zero modes (rattlers, the rotation
#: in a circular wall) move by F_residual / delta: with the previous relaxation's residual at most
#: 1e-6 of the mean contact force (~ k_n u, u <~ 0.1 d_S) that is <~ 0.1 d_S * 1e-6 / 1e-6 ... i.e. the
#: overlap scale, well inside the Verlet skin. Soft physical modes with eigenvalue lambda are
#: under-predicted by the factor lambda / (lambda + delta); at 1e-6 k_n that matters only for modes
#: softer than ~1e-5 k_n, which FIRE finishes anyway.
LINEAR_SHIFT = 1e-6
#: A prediction that raises the elastic energy is halved at most this often before it is dropped.
MAX_HALVINGS = 3


class Prediction(NamedTuple):
    """A predicted start for the relaxation: the packing to relax, which predictor made it, whether it
    was accepted (False: ``packing`` is the input unchanged), the elastic energies before and after
    (units K_n d_S^2) and the largest disk displacement applied (units d_S)."""

    packing: Packing
    method: str
    accepted: bool
    energy_before: float
    energy_after: float
    max_displacement: float


def _geometry(p: Packing):
    """Disk-disk contacts (pairs, unit normals i->j, overlaps) and disk-wall contacts (index, outward
    normal, overlap) at the current positions."""
    pos, r = p.positions, p.radii
    pairs = contact_pairs(pos, r, p.boundary)
    d = p.boundary.displacement(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    dist = np.hypot(d[:, 0], d[:, 1])
    u = r[pairs[:, 0]] + r[pairs[:, 1]] - dist
    keep = u > 0.0
    pairs, d, dist, u = pairs[keep], d[keep], dist[keep], u[keep]
    normal = d / dist[:, None]
    w = p.boundary.wall_contacts(pos, r)
    return pairs, normal, u, w.index, w.normal, w.overlap


def _wall_kn(p: Packing) -> float:
    return p.boundary.wall_law(p.law).kn


def elastic_forces(p: Packing) -> tuple[np.ndarray, float]:
    """Elastic (spring-only) force on each disk (N, 2), units K_n d_S, and the elastic energy
    sum k u^2 / 2 (units K_n d_S^2) of a frictionless packing at rest (Eq. 1 of the paper, no dashpots)."""
    pairs, normal, u, k, wn, uw = _geometry(p)
    kn, knw = p.law.kn, _wall_kn(p)
    f = (kn * u)[:, None] * normal  # on j, along i -> j
    force = np.zeros((p.n, 2))
    for c in range(2):
        force[:, c] = (np.bincount(pairs[:, 1], f[:, c], p.n) - np.bincount(pairs[:, 0], f[:, c], p.n)
                       - np.bincount(k, knw * uw * wn[:, c], p.n))
    energy = 0.5 * kn * float(u @ u) + 0.5 * knw * float(uw @ uw)
    return force, energy


def stiffness_matrix(p: Packing) -> sp.csc_matrix:
    """The contact stiffness K (2N x 2N, units K_n) of a frictionless packing: each disk-disk contact
    adds k_n n n^T to the (i, i) and (j, j) blocks and -k_n n n^T to (i, j), (j, i); each wall contact
    k_nw w w^T to (k, k). Symmetric positive semi-definite (the true Hessian without its geometric term)."""
    pairs, normal, _, k, wn, _ = _geometry(p)
    kn, knw = p.law.kn, _wall_kn(p)
    i, j = pairs[:, 0], pairs[:, 1]
    rows, cols, vals = [], [], []
    for a in range(2):
        for b in range(2):
            nn = kn * normal[:, a] * normal[:, b]
            rows += [2 * i + a, 2 * j + a, 2 * i + a, 2 * j + a, 2 * k + a]
            cols += [2 * i + b, 2 * j + b, 2 * j + b, 2 * i + b, 2 * k + b]
            vals += [nn, nn, -nn, -nn, knw * wn[:, a] * wn[:, b]]
    size = 2 * p.n
    return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(size, size))


def _accept(p: Packing, dx: np.ndarray, method: str, energy0: float, move) -> Prediction:
    """Apply ``move(dx)`` when it lowers the energy, halving dx up to MAX_HALVINGS times; else keep p."""
    for _ in range(MAX_HALVINGS + 1):
        try:
            q = move(dx)
        except InputError:  # a centre pushed outside the wall: too long a step
            dx = 0.5 * dx
            continue
        energy = _spring_energy(q) if p.law.frictional else elastic_forces(q)[1]
        if energy < energy0:
            return Prediction(q, method, True, energy0, energy, float(np.hypot(dx[:, 0], dx[:, 1]).max()))
        dx = 0.5 * dx
    return Prediction(p, method, False, energy0, energy0, 0.0)


def _spring_energy(p: Packing) -> float:
    """Elastic energy the kernel reports (normal and tangential springs), units K_n d_S^2."""
    _, stats = System(p).forces()
    return float(stats.energy)


def predict_linear(p: Packing, shift: float = LINEAR_SHIFT) -> Prediction:
    """One stiffness-matrix Newton step (module docstring) from the frictionless packing ``p``."""
    if p.law.frictional:
        raise InputError("the linear-response predictor is for frictionless packings (mu = 0); use "
                         "predictor='extrapolate' for frictional ones.")
    force, energy0 = elastic_forces(p)
    if energy0 == 0.0:
        return Prediction(p, "linear", False, 0.0, 0.0, 0.0)
    K = stiffness_matrix(p) + sp.identity(2 * p.n, format="csc") * (shift * p.law.kn)
    dx = spsolve(K, force.ravel()).reshape(p.n, 2)
    if not np.all(np.isfinite(dx)):
        return Prediction(p, "linear", False, energy0, energy0, 0.0)
    return _accept(p, dx, "linear", energy0, lambda d: _moved(p, d))


def predict_extrapolate(p: Packing, previous: np.ndarray, scale: float = 1.0) -> Prediction:
    """Move ``p`` by ``scale * previous`` (the last step's non-affine displacement, (N, 2), units d_S),
    loading frictional springs with that displacement (module docstring)."""
    previous = np.asarray(previous, dtype=float)
    if previous.shape != (p.n, 2) or not np.all(np.isfinite(previous)):
        raise InputError(f"the previous displacement must be a finite ({p.n}, 2) array, got shape "
                         f"{previous.shape}.")
    energy0 = _spring_energy(p) if p.law.frictional else elastic_forces(p)[1]
    if energy0 == 0.0 or not np.any(previous):
        return Prediction(p, "extrapolate", False, energy0, energy0, 0.0)
    return _accept(p, scale * previous, "extrapolate", energy0, lambda d: _moved(p, d))


def _moved(p: Packing, dx: np.ndarray) -> Packing:
    """``p`` with the disks moved by dx; frictional springs loaded with dx by the kernel's own update."""
    if not p.law.frictional:
        return p.replace(positions=p.boundary.wrap(p.positions + dx))
    s = System(p.at_rest())
    s.pos += dx
    s.dq[:, :2] = dx
    s.rebuild()  # springs carried by pair onto the list at the new positions
    s.forces()  # rotates each spring onto its new tangent, adds the tangential slip, applies the cap
    return s.to_packing(at_rest=True)
