"""The one wrapper that keeps callback exceptions from reaching the executor."""
from __future__ import annotations

import functools
from typing import Callable

from usv_core.errors import UsvError


def guarded(logger, callback: Callable) -> Callable:
    """Wrap `callback`: a typed error (UsvError) is logged with its message, anything else with
    its type; nothing escapes to the executor, so the node keeps running."""
    @functools.wraps(callback)
    def wrapper(*args):
        try:
            callback(*args)
        except UsvError as exc:
            logger.error(f"{callback.__name__}: {exc}")
        except Exception as exc:  # noqa: BLE001 - the catch-all: log, keep running
            logger.error(f"{callback.__name__}: unexpected {type(exc).__name__}: {exc}")
    return wrapper
