"""
Exception types raised at the core's boundaries.

Every invalid input to the core raises one of these (all are ``ValueError`` subclasses, so a caller
that only knows ``ValueError`` still catches them); the message names the offending argument.
"""


class InvalidParameterError(ValueError):
    """A configuration parameter is outside its valid range."""


class InvalidInputError(ValueError):
    """A runtime input (points, matrices, velocities) is malformed or not finite."""


class DegenerateGeometryError(InvalidInputError):
    """The input is well formed but geometrically degenerate (too few or collinear points, ...)."""
