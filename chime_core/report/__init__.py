"""Reports on finished runs: competence curves, the hierarchy graph, a trajectory, ``summary.md``.

:func:`build_report` does it all; :mod:`chime_core.report.command` is the
``chime report`` command around it. The figures follow the paper's Fig. 4.

Internal: its modules may change between versions; Python users read a run
folder with :func:`chime_core.load_run`.
"""

from chime_core.report.build import Report, build_report

__all__ = ["Report", "build_report"]
