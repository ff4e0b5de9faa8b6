"""Experiments: building a run from its spec, run folders, checkpoints, retests, ablations over seeds.

Internal: its modules may change between versions. Python users import
:func:`~chime_core.run_from_spec`, :func:`~chime_core.resume_run` and
:func:`~chime_core.build_learner` from :mod:`chime_core`.
"""
