"""Codes the compiled kernels use to tell controller kinds apart (one definition)."""

#: ``F(s) = a (s0 - s)``.
LINE = 0
#: The RBF network of eq. (6) with equally spaced centres.
RBF = 1
