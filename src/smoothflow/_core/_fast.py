"""Floating-point flags for the hot loops.

LLVM may reassociate and contract (fused multiply-add) sums and use
approximate reciprocals, which lets it vectorise; it may NOT assume that
values are finite (no ``nnan``/``ninf``), so NaN and Inf still propagate to
the blow-up checks.
"""

FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}
