"""The engine: the exploration loop, the hierarchy and its update, hierarchical execution, the testbench.

Internal: the engine runs on components it is handed (see
:mod:`chime_core.experiment.compose`) and its modules may change between
versions. Plugin authors and Python users import from :mod:`chime_core`.
"""
