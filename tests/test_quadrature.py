"""Span integration: the kernel's Gauss-Legendre rule is exact for its polynomial integrands."""

import math

import numpy as np
import pytest

from fmu_rotor import kernel
from fmu_rotor.params import RotorParams
from fmu_rotor.trim import KNOT

GL2 = np.polynomial.legendre.leggauss(2)
GL3 = np.polynomial.legendre.leggauss(3)
GL64 = np.polynomial.legendre.leggauss(64)


def _loads(K, psi, s6, u, op, rule, split=True):
    return np.array(kernel.blade_span_loads(psi, *s6, u, op, K, rule[0], rule[1], split))


def _cases():
    rng = np.random.default_rng(3)
    op = np.array([100 * KNOT, math.radians(4.5), 0.011])
    for psi in (math.radians(270.0), math.radians(250.0), math.radians(90.0), 1.0):
        s6 = np.r_[rng.uniform(-0.05, 0.08), rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.02),
                   rng.uniform(-1, 1, 3)]
        u = np.array([0.19, 0.025, -0.045, math.radians(1.5), math.radians(-0.7)])
        yield psi, s6, u, op


@pytest.mark.parametrize("twist,rule", [(0.0, GL2), (math.radians(-8.0), GL3)])
def test_low_order_rule_is_exact(twist, rule):
    """The kernel's rule equals a 64-point rule (exact to degree 127) to rounding.

    Untwisted blade: integrands are cubic in r, two points suffice; with first-order twist they
    are quintic and three points are needed.  Tolerance 1e-11 relative: rounding only.
    """
    K = kernel.kernel_constants(RotorParams(twist_rad=twist))
    for psi, s6, u, op in _cases():
        lo = _loads(K, psi, s6, u, op, rule)
        hi = _loads(K, psi, s6, u, op, GL64)
        scale = np.abs(hi).max()
        assert np.max(np.abs(lo - hi)) < 1e-11 * scale


def test_two_points_are_not_enough_with_twist():
    """The exactness claim can fail: with twist the 2-point rule is visibly wrong."""
    K = kernel.kernel_constants(RotorParams(twist_rad=math.radians(-8.0)))
    psi, s6, u, op = next(_cases())
    lo = _loads(K, psi, s6, u, op, GL2)
    hi = _loads(K, psi, s6, u, op, GL64)
    assert np.max(np.abs(lo - hi)) > 1e-6 * np.abs(hi).max()


def test_reverse_flow_split_against_fine_composite_rule():
    """Against a fine composite rule that knows nothing of the reverse-flow split.

    At psi = 270 deg and 100 kt the reverse-flow circle (r < mu R = 1.28 m) crosses the
    root cut-out at 0.8 m, so the integrand has a kink.  A 40 000-panel composite 2-point rule
    without splitting converges to the split result; its error from the kink is O(h^2) (h = 0.15
    mm on the 6 m flap-neutral piece), below 1e-7 relative here (1.4e-7 with 20 000 panels).
    Without the split the kernel's 2-point rule would be off by more.
    """
    K = kernel.kernel_constants(RotorParams())
    psi, s6, u, op = next(_cases())
    exact = _loads(K, psi, s6, u, op, GL2, split=True)
    nodes, weights = GL2
    n = 40000
    x = ((np.arange(n)[:, None] * 2 + 1 + nodes[None, :]) / n - 1).ravel()
    w = np.repeat(weights[None, :] / n, n, axis=0).ravel()
    # a composite rule on [-1, 1] applied per span piece, still without the split
    fine = _loads(K, psi, s6, u, op, (x, w), split=False)
    scale = np.abs(exact).max()
    assert np.max(np.abs(fine - exact)) < 1e-7 * scale
    nosplit = _loads(K, psi, s6, u, op, GL2, split=False)
    assert np.max(np.abs(nosplit - exact)) > 1e-5 * scale
