"""Hierarchical, closed-loop execution of goals (paper §III-C, §III-E).

``Executor.pursue(model, target)`` plans in the model's outcome space, takes
the first waypoint, and decomposes the change it asks for down the hierarchy
until a primitive command comes out; one primitive per iteration, then
everything is re-planned from the new state. The modules, by job:

* ``executor`` -- the :class:`Executor`: the world as the engine sees it, the
  one place primitives are sent, and the parts below put together;
* ``strategy`` -- :class:`Exploring` (the learner's) or :class:`Exploiting`
  (the testbench's): what the executor does differently when it explores;
* ``pursuit`` -- closed-loop pursuit and the decomposition down the hierarchy;
* ``contexts`` -- context planning: reaching where the evidence was gathered;
* ``shooting`` -- shooting MPC through one model's forward model;
* ``chain`` -- shooting through a chain of models at once (a model acting through a learned policy);
* ``guards`` -- keeping the outcome a context is reached for from being moved away;
* ``stepper`` -- :class:`ModelStepper`, the step model a planner plans with;
* ``result`` -- :class:`PursuitResult`.
"""

from chime_core.engine.execution.executor import Executor
from chime_core.engine.execution.result import PursuitResult
from chime_core.engine.execution.stepper import ModelStepper
from chime_core.engine.execution.strategy import ExecutionStrategy, Exploiting, Exploring

__all__ = ["ExecutionStrategy", "Executor", "Exploiting", "Exploring", "ModelStepper", "PursuitResult"]
