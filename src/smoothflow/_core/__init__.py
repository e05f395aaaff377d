"""Numba compute core.

Everything in this package is plain functions over plain arrays and scalars:
inputs first, outputs last, nothing returned where an output array is given.
It imports nothing from the rest of smoothflow, so it can be read, tested and
profiled on its own, and it runs under ``NUMBA_DISABLE_JIT=1`` for debugging.

Conventions used in every kernel
--------------------------------
``x_ij = x_i - x_j`` (minimum image on periodic axes), ``r_ij = |x_ij|`` and
``dW_ij = grad_i W(x_ij, h) = F(r_ij) x_ij`` with ``F = (dW/dr) / r``.
Particle kinds: ``0`` fluid, ``1`` wall.
"""
