"""Errors that end a run on purpose, with a message for the person running it."""

from __future__ import annotations


class RunStopped(RuntimeError):
    """An env or recipe stops the run now (e.g. a device that stopped answering): the
    entry point prints the message and exits non-zero; the last checkpoint stands."""


class StopRequested(KeyboardInterrupt):
    """Raised by `loco.loop.run.Run.record` after a SIGTERM (a scheduler's pre-emption,
    `kill <pid>`): the run saved at a batch boundary and said how to resume."""
