"""The redundant-leg designer: where to attach m = 1..3 redundant legs for a task workspace
and a load envelope (docs/design.md).

:mod:`~stewart_apc.design.workspace` and :mod:`~stewart_apc.design.loads` read the inputs,
:mod:`~stewart_apc.design.placement` encodes a candidate inside its mounting regions and
checks its stroke, joint angles and clearance, :mod:`~stewart_apc.design.evaluation` scores
it with batched statics and :mod:`stewart_apc.preload.worst_case`,
:mod:`~stewart_apc.design.search` runs differential evolution over the candidates (each
generation through a map: serial, or on Dask through :mod:`~stewart_apc.design.scale_out`)
and keeps the Pareto front, and :mod:`~stewart_apc.design.exact_check` re-evaluates the
front's candidates with the rigid multibody model at the workspace's extremes.
"""
