"""A sweep that stopped before its end: :class:`SweepError`, whose message is one line for
the user saying what is stored and how to go on.

Bad input (a sweep file, a value, an option) is a :class:`~sandpic.scene.SceneError`,
raised before anything runs; a :class:`SweepError` is raised once a sweep has started and
could not go on: its scheduler went away (:class:`~sandpic.sweep.runner.SchedulerLost`),
its results folder's disk filled (:class:`~sandpic.sweep.runner.DiskFull`), or its results'
URL went out of reach (:class:`~sandpic.sweep.runner.URLLost`). Every run stored until then
is kept, and running the same sweep again runs only what is missing.
"""

__all__ = ["SweepError"]


class SweepError(RuntimeError):
    """A sweep stopped before its end; the message is one line: what is stored, and how
    to go on (the command line prints it as ``sandpic: error: ...``)."""
