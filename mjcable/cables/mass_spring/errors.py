"""The one exception of the mass-spring cable's solvers."""

from __future__ import annotations

from mjcable.errors import MjcableError


class SolveFailure(MjcableError, ArithmeticError):
    """A linear or nonlinear solve did not succeed (CG breakdown or no convergence, singular
    matrix, Newton stall). The message is one line; ``iterations`` and ``residual`` say how far it
    got (None where meaningless)."""

    def __init__(self, message: str, iterations: int | None = None, residual: float | None = None):
        self.iterations = iterations
        self.residual = residual
        super().__init__(message)
