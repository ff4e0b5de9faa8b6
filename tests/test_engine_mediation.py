"""Direct or indirect parent: the screening-off test that keeps the reward on the object."""

from types import SimpleNamespace

import numpy as np

from chime_core.engine.config import HierarchyConfig, StatisticsConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Candidate, Evaluation, Hierarchy, HierarchyUpdater
from chime_core.engine.hierarchy.events import CREATE
from chime_core.engine.hierarchy.mediation import screens_off
from chime_core.engine.hierarchy.proxies import is_proxy
from chime_core.engine.hierarchy.variants import default_structure, swap_candidates
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, ModelStructure
from chime_core.registry import load_registry
from chime_core.spaces import Space


def _room_rows(n: int = 3000, seed: int = 0, pushed_right: bool = False) -> Dataset:
    """Wheels move the robot; the robot pushes object 1 or object 2 now and then; the reward
    changes on a quarter of the rows where either object moved, never otherwise (with
    ``pushed_right``: exactly when object 2 is pushed to the right)."""
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1)), Space("distractor", "primitive", (-1,), (1,))],
        [Space("robot", "observable", (0, 0), (1, 1)), Space("object1", "observable", (0, 0), (1, 1)),
         Space("object2", "observable", (0, 0), (1, 1)), Space("reward", "observable", (0,), (1,)),
         Space("offset", "observable", (-1, -1), (1, 1))],
    )
    data = Dataset(layout)
    rng = np.random.default_rng(seed)
    state = np.concatenate([np.full(6, 0.5), [0.0], np.zeros(2)])
    for _ in range(n):
        wheels = rng.random() < 0.9
        after = state.copy()
        if wheels:
            after[0:2] += rng.normal(0, 0.01, 2)
            pushed = rng.random()
            if pushed < 0.1:
                after[2:4] += rng.normal(0, 0.01, 2)
            elif pushed < 0.2:
                after[4:6] += rng.normal(0, 0.01, 2)
            if pushed_right:
                if 0.1 <= pushed < 0.2 and after[4] > state[4]:
                    after[6] = 1.0 - after[6]
            elif pushed < 0.2 and rng.random() < 0.25:
                after[6] = 1.0 - after[6]
        after[:6] = np.clip(after[:6], 0.0, 1.0)
        after[7:9] = after[2:4] - after[0:2]  # object 1's offset from the robot: moves with either
        name, value = ("wheels", rng.uniform(-1, 1, 2)) if wheels else ("distractor", rng.uniform(-1, 1, 1))
        data.append(name, value, state, after)
        state = after
    return data


def _room_hierarchy() -> tuple[Hierarchy, HierarchyUpdater]:
    """H of the room below the reward (wheels → robot → object 1, object 2) and an updater for it."""
    hierarchy = Hierarchy()
    for outcome, policy in (("robot", "wheels"), ("object1", "robot"), ("object2", "robot")):
        hierarchy.models[outcome] = SimpleNamespace(structure=ModelStructure(outcome, policy, (ContextRef(outcome),)))
    updater = HierarchyUpdater(HierarchyConfig(statistics=StatisticsConfig(min_events=10)),
                               load_registry().build("competence", "knn_gain"), np.random.default_rng(0))
    return hierarchy, updater


def test_each_object_screens_off_the_robot_from_the_reward_but_not_from_the_other_object():
    data = _room_rows()
    robot = ("robot", None)
    assert screens_off(data, "reward", robot, ("object2", None), min_events=10)
    assert screens_off(data, "reward", robot, ("object1", None), min_events=10)
    assert screens_off(data, "reward", ("wheels", None), ("object2", None), min_events=10)
    # the robot pushes object 1 on rows where object 2 stays put: no screening off
    assert not screens_off(data, "object1", robot, ("object2", None), min_events=10)
    # the robot itself is not screened off from its wheels by an object
    assert not screens_off(data, "robot", ("wheels", None), ("object1", None), min_events=10)
    # too few events on the deep rows: no verdict
    assert not screens_off(data, "reward", robot, ("object2", None), min_events=10_000)


def test_parsimony_keeps_the_reward_on_the_object_not_on_the_robot_that_pushes_it():
    """Within the margin of each other, the shallower robot would win on depth alone; the object
    screens it off, so it is the one chosen — in creation and in a swap."""
    data = _room_rows()
    hierarchy, updater = _room_hierarchy()
    assert hierarchy.below("object2") == {"robot", "wheels"}
    by_robot = ModelStructure("reward", "robot", (ContextRef("reward"),), (0, 1))
    by_object = ModelStructure("reward", "object2", (ContextRef("reward"),))
    for object_gain in (0.28, 0.15):  # within the parsimony margin, and well below it
        scored = [Candidate(by_robot, 0.30, CREATE, 3000), Candidate(by_object, object_gain, CREATE, 3000)]
        assert updater.choice.parsimonious(scored, data, hierarchy).structure == by_object
    assert updater.proxies.is_direct_over(by_object, by_robot, data, hierarchy)
    assert not updater.proxies.is_direct_over(by_robot, by_object, data, hierarchy)
    # what a swap away from object 2 must also pass: object 1 screens the robot off, object 1's
    # offset (which moves with the robot, so covers both objects' pushes) does not
    hierarchy.models["offset"] = SimpleNamespace(structure=ModelStructure("offset", "robot", ()))
    assert updater.proxies.is_direct_over(by_object.with_policy("object1"), by_robot, data, hierarchy)
    assert not updater.proxies.is_direct_over(by_object.with_policy("offset"), by_robot, data, hierarchy)


def test_a_direct_parent_the_screen_left_out_is_created_instead_of_the_robot():
    """The cheap screen passed only the robot for the reward; object 2, above it in H, screens it
    off and explains the reward, so creation takes object 2."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    by_robot = default_structure("reward", "robot", data, (0, 1))
    with updater.decision():
        found = updater.choice.direct_instead(Candidate(by_robot, 0.2, CREATE, 3000), ["robot"], data, hierarchy)
    assert found is not None and found.structure.policy == "object2", found


def test_a_model_keeps_the_value_of_its_whole_policy_space_as_context():
    """``reward <- object2 | object2``: through that context the executor asks object 2 to end
    where the evidence left it. However well another context scores, it does not replace it, and a
    swap keeps the new policy's own value."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    own = ModelStructure("reward", "object2", (ContextRef("object2"),))
    assert own.sees_own_policy(ContextRef("object2"))
    assert not own.sees_own_policy(ContextRef("object2", (0,)))
    assert not ModelStructure("reward", "robot", (ContextRef("robot"),), (0, 1)).sees_own_policy(ContextRef("robot"))
    with updater.decision():
        assert updater.contexts.replaced(own, -np.inf, data, hierarchy, ["robot"]) is None
        other = own.with_contexts((ContextRef("offset"),))
        replaced = updater.contexts.replaced(other, -np.inf, data, hierarchy, ["robot"])
        assert replaced is not None and replaced.structure.contexts == (ContextRef("robot"),)
    swaps = swap_candidates(own, "object1", None, data)
    assert [s.contexts for s in swaps] == [(ContextRef("object1"),)]


def test_a_context_tried_in_place_of_the_defaults_keeps_the_policy_value():
    """Creation also tries each stateful space as context in place of the default ones; for a model
    that sees its policy's value, that value stays (``reward <- object2 | offset`` alone cannot
    tell where object 2 lies)."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    default = default_structure("reward", "object2", data)
    assert set(default.contexts) == {ContextRef("reward"), ContextRef("object2")}
    tried = []

    def evaluate(structure, dataset, baseline=True, **_):
        if not baseline:  # the contexts are chosen by skill()
            tried.append(structure)
        return Evaluation(1.0, 3000, 100)

    updater.evaluator.evaluate = evaluate
    updater.choice.with_best_context([Candidate(default, 0.1, CREATE, 3000)], data, hierarchy)
    assert len(tried) >= 2
    assert all(ContextRef("object2") in s.contexts for s in tried), [s.label for s in tried]
    assert any(ContextRef("reward") not in s.contexts for s in tried)  # the defaults were replaced
    assert len(set(tried)) == len(tried)  # no candidate judged twice


def test_a_settled_model_whose_outcome_has_not_changed_since_is_not_refined_again():
    """Object 1 out of the room: its offset frozen, it cannot move however the robot drives. Rows
    gathered then would talk its push model out of the context it pushes from, so the model is
    re-judged only once its outcome has changed again."""
    data = _room_rows(2000)
    hierarchy, updater = _room_hierarchy()
    del hierarchy.models["object2"], hierarchy.models["robot"]
    updater.schedule.settled("object1", len(data), updater.counter.changes_of("object1", data))
    state = data.column("after")[-1].copy()
    rng = np.random.default_rng(1)
    for _ in range(1000):  # the robot drives, object 1 stays where it is
        after = state.copy()
        after[0:2] = np.clip(after[0:2] + rng.normal(0, 0.01, 2), 0.0, 1.0)
        data.append("wheels", rng.uniform(-1, 1, 2), state, after)
        state = after
    assert updater.schedule.next_model(data, hierarchy) is None
    after = state.copy()
    after[2] += 0.01  # pushed once more
    data.append("wheels", rng.uniform(-1, 1, 2), state, after)
    assert updater.schedule.next_model(data, hierarchy) == "object1"


def test_refinement_goes_to_the_model_judged_longest_ago_even_while_others_are_unsettled():
    """New models keep changing at their first refinements; when they went first outright, a model
    settled long ago waited many updates for the refinement it was due (docs/decisions/0016)."""
    data = _room_rows(2000)
    hierarchy, updater = _room_hierarchy()
    schedule = updater.schedule
    schedule.changed("object1")
    schedule.changed("object2")
    schedule.settled("robot", 500, 0)  # settled long ago, its data grew since
    for outcome, rows in (("robot", 500), ("object1", 1900), ("object2", 1950)):
        schedule.judged(outcome, rows)
    # the second time, the robot was judged just now: an unsettled one goes
    assert [schedule.next_model(data, hierarchy) for _ in range(2)] == ["robot", "object1"]


def test_a_proxy_goes_to_the_direct_parent_above_the_space_it_restates():
    """``reward <- offset``: the offset (object 1 minus the robot) moves exactly as the robot does on
    every reward row, so it restates the robot; but object 2, above the robot, screens the robot off
    (the reward changes exactly when object 2 is pushed right). The refinement takes the reward to
    object 2, not to the robot for good (docs/decisions/0013)."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    hierarchy.models["offset"] = SimpleNamespace(structure=ModelStructure("offset", "wheels", ()))
    current = ModelStructure("reward", "offset", (ContextRef("offset"), ContextRef("reward")))
    hierarchy.models["reward"] = SimpleNamespace(structure=current, created_at=0)
    hierarchy.gains = {"robot": 0.9, "offset": 0.5}  # the robot is the better controlled: the simpler space
    by_robot = current.with_policy("robot", (0, 1))
    gains = {"offset": 0.44, "robot": 0.22, "object2": 0.41}  # the proxy scores best

    def evaluate(structure, dataset, **kw):  # the proxy as it stands scores best; changing its contexts does not pay
        gain = gains.get(structure.policy, 0.0) if structure.policy != "offset" or structure == current else 0.3
        return Evaluation(gain, 3000, 100)

    updater.evaluator.evaluate = evaluate
    with updater.decision():
        assert is_proxy(current, by_robot, data)  # what would send the reward to the robot
        events = updater.refine_model(3000, data, hierarchy, lambda s, created, previous=None: SimpleNamespace(
            structure=s, created_at=created), "reward", hierarchy.models["reward"])
    assert [e.action for e in events] == ["swap_policy"]
    assert hierarchy.models["reward"].structure.policy == "object2", events[0].model


def test_creation_sent_back_from_a_proxy_takes_the_candidate_that_screens_the_restated_space_off():
    """``reward <- offset`` scores best and the offset restates the robot, so creation would go to
    ``reward <- robot``; but object 2, a candidate too, screens the robot off: every reward change
    comes with object 2 pushed. Creation takes object 2 (docs/decisions/0013)."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    hierarchy.models["offset"] = SimpleNamespace(structure=ModelStructure("offset", "robot", ()))
    hierarchy.gains = {"robot": 0.9, "object2": 0.5, "offset": 0.5}
    gains = {"offset": 0.45, "robot": 0.29, "object2": 0.36}

    def evaluate(structure, dataset, permute_policy=False, trial=0, **_):
        return Evaluation(0.0 if permute_policy else gains.get(structure.policy, -1.0), 3000, 100)

    updater.evaluator.evaluate = evaluate
    with updater.decision():
        assert is_proxy(ModelStructure("reward", "offset", ()), ModelStructure("reward", "robot", ()), data)
        best = updater.creation.best("reward", ["offset", "robot", "object2"], data, hierarchy)
    assert best is not None and best.structure.policy == "object2", best.structure.label


def _refined(updater, hierarchy, data, current, own_gain: float, other_gain, skill=None) -> list:
    """Refine ``current`` once at 2,000 rows, its own gain given and every other structure's
    from ``other_gain(structure)`` (and, with ``skill``, every skill from it)."""
    hierarchy.models[current.outcome] = SimpleNamespace(structure=current, created_at=1000)

    def evaluate(structure, dataset, **kw):
        return Evaluation(own_gain if structure == current else other_gain(structure), 2000, 66)

    updater.evaluator.evaluate = evaluate
    if skill is not None:
        updater.evaluator.skill = skill
    with updater.decision():
        return updater.refine_model(2000, data, hierarchy, lambda s, created, previous=None: SimpleNamespace(
            structure=s, created_at=created), current.outcome, hierarchy.models[current.outcome])


def test_a_model_that_no_longer_passes_hears_every_policy_again_and_predicts_the_change():
    """``object2 <- wheels (absolute)``: created early, when from the reset pose the wheels alone
    said where object 2 goes, while the robot's screen, taken before object 2 had a model and never
    again, was under the threshold. Its gain has fallen under creation's test and the robot's
    model would now gain well, but a stale screen would keep the robot from ever being tried. A
    model whose gain no longer passes creation's test is judged against every policy; one that
    passes still trusts the screen. A swap predicts the change: a value after the iteration is for a
    primitive that may set it (docs/decisions/0018)."""
    data = _room_rows()
    hierarchy, updater = _room_hierarchy()
    current = ModelStructure("object2", "wheels", (ContextRef("object2"),), absolute=True)
    assert current.with_policy("robot", (0, 1)).absolute is False

    updater.screen.remember("object2", "robot", 800, 0.026)  # under screen_threshold (0.03)

    def refined(own_gain: float) -> list:
        return _refined(updater, hierarchy, data, current, own_gain,
                        lambda structure: 0.25 if structure.policy == "robot" else -0.1)

    events = refined(-0.006)
    assert [e.action for e in events] == ["swap_policy"], events
    swapped = hierarchy.models["object2"].structure
    assert swapped.policy == "robot" and not swapped.absolute, swapped.label
    assert refined(0.3) == []  # passing: the robot's screen still spares its evaluation


def test_a_model_that_no_longer_passes_looks_for_another_policy_before_changing_its_contexts():
    """``reward <- robot`` no longer passes creation's test while ``reward <- object2`` would gain
    well, but each refinement can find a context to add or take out (each pays a little in skill),
    and a swap used to be looked for only when no context change was. A model that no longer passes
    looks for a policy first; one that passes still settles its contexts first (docs/decisions/0018)."""
    data = _room_rows(pushed_right=True)
    hierarchy, updater = _room_hierarchy()
    current = ModelStructure("reward", "robot", (ContextRef("reward"),))

    def skill(structure, dataset, permute=None):  # one more context always pays in skill
        return 0.0 if permute is not None else 0.3 + 0.1 * len(structure.contexts)

    def refined(own_gain: float) -> list:
        return _refined(updater, hierarchy, data, current, own_gain,
                        lambda structure: 0.25 if structure.policy == "object2" else -0.1, skill)

    events = refined(0.01)
    assert [e.action for e in events] == ["swap_policy"], events
    assert hierarchy.models["reward"].structure.policy == "object2"
    assert [e.action for e in refined(0.3)] == ["add_context"]  # passing: contexts first, as before


def _held_stick_rows(n: int, stick_dim: int, cup: bool = False) -> Dataset:
    """An arm moves a 3-D hand at random; a held stick of ``stick_dim`` dimensions follows the hand's
    first ``stick_dim``; with ``cup``, a 3-D observable that never moves."""
    observables = [Space("hand", "observable", (0, 0, 0), (1, 1, 1)),
                   Space("stick", "observable", (0,) * stick_dim, (1,) * stick_dim)]
    if cup:
        observables.append(Space("cup", "observable", (0, 0, 0), (1, 1, 1)))
    data = Dataset(SpaceLayout([Space("arm", "primitive", (-1, -1, -1), (1, 1, 1))], observables))
    rng = np.random.default_rng(0)
    state = np.full(3 + stick_dim + 3 * cup, 0.5)
    for _ in range(n):
        after = state.copy()
        after[0:3] = np.clip(after[0:3] + rng.normal(0, 0.05, 3), 0.0, 1.0)
        stick = slice(3, 3 + stick_dim)
        after[stick] = np.clip(after[stick] + (after[0:stick_dim] - state[0:stick_dim]), 0.0, 1.0)
        data.append("arm", rng.uniform(-1, 1, 3), state, after)
        state = after
    return data


def test_a_screen_under_the_threshold_never_hides_the_other_forms_of_the_space_a_model_acts_through():
    """``stick <- hand[1,2] | hand, stick``, the hand's screen for the stick taken early and under the
    threshold: a refinement still scores the whole hand (the model acting through it is the evidence
    against that verdict) and swaps to it when it explains better; a space the model does not act
    through stays skipped."""
    data = _held_stick_rows(600, stick_dim=3, cup=True)
    hierarchy = Hierarchy()
    hierarchy.models["hand"] = SimpleNamespace(structure=ModelStructure("hand", "arm", (ContextRef("hand"),)))
    hierarchy.models["cup"] = SimpleNamespace(structure=ModelStructure("cup", "arm", (ContextRef("cup"),)))
    current = ModelStructure("stick", "hand", (ContextRef("hand"), ContextRef("stick")), (1, 2))
    hierarchy.models["stick"] = SimpleNamespace(structure=current)
    updater = HierarchyUpdater(HierarchyConfig(statistics=StatisticsConfig(min_events=10)),
                               load_registry().build("competence", "knn_gain"), np.random.default_rng(0))
    threshold = updater.config.statistics.screen_threshold
    for feature in ("hand", "cup"):
        updater.screen.remember("stick", feature, len(data), threshold / 2)
    scored = []
    gains = {None: 0.6, (1, 2): 0.5}

    def evaluate(structure, dataset, **_):
        scored.append(structure)
        gain = {"hand": gains.get(structure.policy_dims, 0.0), "cup": 0.9}.get(structure.policy, 0.0)
        return Evaluation(gain, 600, 600)

    updater.evaluator.evaluate = evaluate
    updater.evaluator.accepts = lambda *_: True
    with updater.decision():
        best = updater.swaps.best_swap(current, 0.5, data, hierarchy, trust_screen=True)
    assert best is not None and best.structure == current.with_policy("hand", None), best
    assert all(s.policy != "cup" for s in scored)  # the screen's verdict still holds for other spaces


def test_a_policy_leaves_a_dimension_out_only_when_that_explains_better_by_epsilon():
    """Of one policy space, creation takes the whole space unless some of its dimensions beat it by ε,
    and a model acting through some dimensions swaps back to the whole space when it loses less than
    ε/2 there (the simpler claim): a dimension left out cannot be asked for when acting."""
    from chime_core.engine.hierarchy.choice import whole_unless_clearly_beaten

    eps = HierarchyConfig().epsilon
    whole = Candidate(ModelStructure("stick", "hand", (ContextRef("stick"),)), 0.60, CREATE, 600)
    some = Candidate(ModelStructure("stick", "hand", (ContextRef("stick"),), (0, 1)), 0.60 + eps / 2, CREATE, 600)
    other = Candidate(ModelStructure("stick", "arm", (ContextRef("stick"),), (0, 1)), 0.9, CREATE, 600)
    assert whole_unless_clearly_beaten(some, [some, whole, other], eps) is whole
    clearly = Candidate(some.structure, 0.60 + 2 * eps, CREATE, 600)
    assert whole_unless_clearly_beaten(clearly, [clearly, whole], eps) is clearly
    assert whole_unless_clearly_beaten(some, [some, other], eps) is some  # no whole form passed
    assert whole_unless_clearly_beaten(whole, [some, whole], eps) is whole


def test_a_model_acting_through_some_dimensions_goes_back_to_the_whole_space_within_half_epsilon():
    data = _held_stick_rows(300, stick_dim=2)
    hierarchy = Hierarchy()
    hierarchy.models["hand"] = SimpleNamespace(structure=ModelStructure("hand", "arm", (ContextRef("hand"),)))
    current = ModelStructure("stick", "hand", (ContextRef("hand"), ContextRef("stick")), (0, 1))
    hierarchy.models["stick"] = SimpleNamespace(structure=current)
    updater = HierarchyUpdater(HierarchyConfig(statistics=StatisticsConfig(min_events=10)),
                               load_registry().build("competence", "knn_gain"), np.random.default_rng(0))
    eps = updater.config.epsilon
    for lost, swapped in ((eps / 4, True), (eps, False)):
        def evaluate(structure, dataset, lost=lost, **_):
            by_dims = {None: 0.5 - lost, (0, 1): 0.5}
            return Evaluation(by_dims.get(structure.policy_dims, 0.0) if structure.policy == "hand" else 0.0, 300, 300)

        updater.evaluator.evaluate = evaluate
        updater.evaluator.accepts = lambda *_: True
        with updater.decision():
            best = updater.swaps.best_swap(current, 0.5, data, hierarchy, trust_screen=False)
        assert (best is not None and best.structure.policy_dims is None) == swapped, (lost, best)
