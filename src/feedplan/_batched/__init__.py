"""Batched evaluation of a plan's segments: every segment class's closed form for all
its segments at once, with their constants stacked into arrays.

:class:`~feedplan._batched.table.SegmentTable` is what :meth:`Plan.state_at_time
<feedplan.plan.Plan.state_at_time>` dispatches through; the forms of the built-in
segment classes are in :mod:`.axis` and :mod:`.closed`, the grouped root solve of the
axis arcs in :mod:`.newton`.
"""
