"""Batched evaluation of a plan's segments: every segment class's closed form for all
its segments at once, with their constants stacked into arrays.

:class:`~feedplan._batched.table.SegmentTable` is what :meth:`Plan.state_at_time
<feedplan.plan.Plan.state_at_time>` dispatches through; the forms of the segment
classes of :mod:`feedplan.arcs` are in :mod:`.axis` and :mod:`.closed`, the grouped root
solve of the axis arcs in :mod:`.newton`. A planner's own segment classes register
their forms in their own modules (FP_CA's acceleration arc, the grid optimizer's station
and rest arcs), so a class's form is registered once one of its segments can exist, and
this package does not import the planners.
"""
