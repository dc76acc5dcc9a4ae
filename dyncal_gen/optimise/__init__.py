# Stage 2: optimal input trajectories (CasADi/IPOPT) and numerical dynamic programming.
"""Optimisation stage: dynamic programming (:mod:`.dp`, :mod:`.dp_study`) and the
one-state torque model it runs on (:mod:`.torque_poly`)."""
