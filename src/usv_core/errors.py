"""Typed errors of the core library.

Every failure the core reports is a subclass of UsvError carrying a message that names the
problem (the parameter, key or file). Nodes map these to result codes in one place.
"""


class UsvError(Exception):
    """Base class of every error the core library raises on purpose."""


class ConfigError(UsvError, ValueError):
    """A configuration value is missing, of the wrong type or out of range."""
