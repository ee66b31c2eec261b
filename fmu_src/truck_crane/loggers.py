"""The physics package's loggers, created at their first message.

Importing :mod:`logging` (with ``traceback``, ``string``, ...) costs a fresh process
3-5 ms, a large share of an FMU's start-up, on which nothing is logged: the modules
that log only on a fallback or a warning hold a :class:`LazyLogger` instead.
"""
from __future__ import annotations


class LazyLogger:
    """Stands for ``logging.getLogger(name)``; imports :mod:`logging` when first used."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name

    def __getattr__(self, attr):
        import logging
        return getattr(logging.getLogger(self.name), attr)
