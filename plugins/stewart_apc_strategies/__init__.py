"""First-party preload strategies, registered through the ``stewart_apc.strategies`` entry
points exactly as a third party's would be.

- ``incremental``: the online search of Fig. 5 (one redundant leg).
- ``interval``: the exact optimum of Eqs. 16-18 for one redundant leg, in closed form.
- ``qp``: Eqs. 16-18 as a quadratic program through qpsolvers, any number of redundant legs.
- ``lp``: linear objectives (total or largest leg force) through HiGHS.
"""
