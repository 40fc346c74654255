"""Errors of drake-hand.

Every failure a user can cause or meet has its own class, all derived from
:class:`DrakeHandError`, so that the CLI reports one clear line (the message)
instead of a traceback. Messages name the cause and, where there is one, the fix.
"""


class DrakeHandError(Exception):
    """Base class of every error drake-hand raises on purpose."""


class ModelError(DrakeHandError):
    """The model files (SDF, package.xml, companion YAML) are missing or malformed."""


class InputError(DrakeHandError, ValueError):
    """An argument is out of range, NaN, or inconsistent with the model."""


class ContactSetError(InputError):
    """A contact set the chosen reduction cannot square, or an invalid contact."""


class SingularConfigurationError(DrakeHandError):
    """The contact Jacobian of the kept joints is singular at this configuration."""


class SolverError(DrakeHandError):
    """A numerical solver did not succeed."""
