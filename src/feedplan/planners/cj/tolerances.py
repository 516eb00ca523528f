"""FP_CJ's tolerances and counts, in one place.

The margins they apply to are normalized (a margin of 1 is the whole bound); the
counts bound a run's events and a pass's back-offs.
"""

#: grid points per arc for event detection
GRID = 49
#: normalized margin below which a limit counts as crossed
CROSS_TOL = 1e-11
#: normalized margin below which a limit counts as touched (the back-off point Q)
TOUCH_TOL = 1e-6
#: |normalized margin| at which a back-off search's root is settled: 1e-7 of TOUCH_TOL,
#: about 100 x the round-off of the margins (:func:`.numerics._brentq_settled`)
SETTLED_TOL = 1e-13
#: a local minimum of a tracked margin above this is not a candidate touch
TRACK_SKIP = 0.05
#: normalized margin at the start of a run below which the run starts on that limit
DEPART_TOL = 1e-9
#: maximum number of events in one run and back-offs in one pass
MAX_EVENTS = 400
MAX_BACKOFFS = 200

#: relative excess over a limit, or jump of s or w between segments, that the final
#: check of a span refuses (the closed forms themselves are exact to round-off)
FINAL_RTOL = 1e-7

#: u(t) may move against the integral of its u-dot by this much of a segment's u-range
U_JUMP_RTOL = 1e-6
