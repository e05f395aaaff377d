"""Numba compute core.

Everything in this package is plain functions over plain arrays and scalars:
inputs first, outputs last, nothing returned where an output array is given.
It imports nothing from the rest of smoothflow, so it can be read, tested and
profiled on its own, and it runs under ``NUMBA_DISABLE_JIT=1`` for debugging.

Conventions used in every kernel
--------------------------------
``x_ij = x_i - x_j`` (Euclidean: the rows ``i`` of a pair pass are the owned
particles, ``nbr_start.shape[0] - 1`` of them, and its neighbour arrays have
the periodic images after them), ``r_ij = |x_ij|`` and
``dW_ij = grad_i W(x_ij, h) = F(r_ij) x_ij`` with ``F = (dW/dr) / r``.
Particle kinds: ``0`` fluid, ``1`` wall.
"""
