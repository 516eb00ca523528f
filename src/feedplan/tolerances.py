"""Named numerical tolerances, documented in one place.

Every tolerance used by more than one module lives here so that a reader can see
what "equal", "on the bound" and "converged" mean throughout the package.
"""

#: Root-finding tolerance in the curve parameter u for events on closed-form arcs.
U_TOL = 1e-12

#: Relative tolerance of adaptive quadrature for arc length.
ARC_LENGTH_RTOL = 1e-13

#: A joint position gap larger than this (mm) is an error in a Composite.
POSITION_GAP_TOL = 1e-9

#: Tangent-direction gap (radians) below which a joint counts as G1.
TANGENT_GAP_TOL = 1e-9

#: Relative jump of r'' (or r''') below which a joint counts as C2 (or C3).
DERIVATIVE_JUMP_RTOL = 1e-9

#: Relative slack allowed on a limit by the planners' own bookkeeping (round-off only).
LIMIT_RTOL = 1e-9

#: Relative excess over a limit that the final guard refuses (every method), and the
#: sampled check (:mod:`feedplan.checks`) with it.
GUARD_RTOL = 1e-6

#: Default tolerance of the independent verification (ratio to the limit).
VERIFY_RTOL = 1e-6

#: Speed |r'(u)| below this fraction of the mean speed counts as a cusp.
CUSP_RTOL = 1e-7
