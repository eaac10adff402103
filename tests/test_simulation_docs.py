"""docs/simulation.md against the simulation, so the page cannot drift from the code.

A pick-up out of reach, then one round of the demo's table setting (seed 7) run in the kitchen,
logged into memory as well as observed; a tagged plan runs after them. Every routine, goal, tag, argument, local variable,
fluent and failure class the log shows must be on the page, each value in the shape the page
gives it. Every name the page lists in its tables must be one the code defines: the routines of
the `roll_sim` modules, their parameters and the locals they set, the registered goal plans,
the steps of the plans, the fluents the robot and the stove create, the kitchen's constants and
the failure classes. The page's example specs are loaded and must find their episodes, with the
data they record, in the same run.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

import roll_sim
from roll_cli.query import load_question_api
from roll_cli.run import plan_function
from roll_exec import Executor, MemorySink, PlanFailure, routine
from roll_exec.executor import _goal_plans  # the goal registry: no public list of it exists
from roll_exec.prolog import PrologEventStore, prolog
from roll_exec.specs import bundled_spec, load_spec
from roll_learn.acquisition import ExperienceStore, Observer
from roll_learn.spec_checks import check_specs
from roll_sim import interleaving
from roll_sim.arms import ARM_JOINTS, ARMS
from roll_sim.demo import open_session, table_setting
from roll_sim.plans import PastaPlan, Stove, TableSetting, lay_the_table
from roll_sim.robot import ObjectOutOfReach, pick_up
from roll_sim.world import PLACES, SURFACES, TABLEWARE, WHEELS

PAGE = Path(__file__).resolve().parents[1] / "docs" / "simulation.md"
SEED = 7
RUN = "simulation-docs"
EXAMPLES_RUN = "simulation-docs-examples"
EXAMPLES = "Examples, one for each kind of anchor"


# -- the page ---------------------------------------------------------------------------------


def names_in(cell: str) -> list[str]:
    """The names written as code in a table cell."""
    return re.findall(r"`([^`]+)`", cell)


def name_of(cell: str) -> str:
    """The one name a table's first column gives."""
    names = names_in(cell)
    assert len(names) == 1, f"docs/simulation.md: the cell {cell!r} should hold one name in backquotes"
    return names[0]


@dataclass
class Page:
    """docs/simulation.md as sections of lines, keyed by their headings' text."""

    sections: dict[str, list[str]]

    @classmethod
    def read(cls, path: Path) -> Page:
        sections: dict[str, list[str]] = {}
        current: list[str] = []
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("#"):
                current = sections.setdefault(line.lstrip("#").strip(), [])
            else:
                current.append(line)
        return cls(sections)

    def section(self, heading: str) -> list[str]:
        assert heading in self.sections, f"docs/simulation.md has no section '{heading}'"
        return self.sections[heading]

    def table(self, heading: str) -> list[dict[str, str]]:
        """The rows of the first table of a section, each a dict from column title to cell."""
        lines = self.section(heading)
        start = next((i for i, line in enumerate(lines) if line.startswith("|")), None)
        assert start is not None, f"docs/simulation.md: section '{heading}' has no table"
        rows = []
        for line in lines[start:]:
            if not line.startswith("|"):
                break
            rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
        titles, body = rows[0], rows[2:]  # rows[1] is the line under the titles
        return [dict(zip(titles, cells, strict=True)) for cells in body]

    def names(self, heading: str) -> list[str]:
        """The names of a section's table: its first column."""
        return [name_of(next(iter(row.values()))) for row in self.table(heading)]

    def prolog_blocks(self, heading: str) -> list[str]:
        text = "\n".join(self.section(heading))
        return re.findall(r"```prolog\n(.*?)```", text, flags=re.DOTALL)


@pytest.fixture(scope="module")
def page() -> Page:
    return Page.read(PAGE)


def variables(page: Page) -> dict[tuple[str, str], dict[str, str]]:
    """The rows of the table of arguments and locals, keyed by (task, variable)."""
    rows = {}
    for row in page.table("Arguments and local variables"):
        key = (name_of(row["task"]), name_of(row["variable"]))
        assert key not in rows, f"docs/simulation.md lists {key[1]} of {key[0]} twice"
        rows[key] = row
    return rows


def failures_column(page: Page, heading: str, first: str) -> dict[str, set[str]]:
    """For each routine or goal, the failure classes its row says it may end with."""
    return {name_of(row[first]): set(names_in(row["may end failed with"])) for row in page.table(heading)}


# -- the values and their shapes ----------------------------------------------------------------


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


SHAPES = {
    "pose(X, Y, Theta)": lambda v: (isinstance(v, tuple) and len(v) == 4 and v[0] == "pose"
                                    and all(map(is_number, v[1:]))),
    "Entity": lambda v: v in TABLEWARE,
    "Arm": lambda v: v in ARMS,
    "[Place, ...]": lambda v: isinstance(v, list) and all(p in PLACES for p in v),
    "[Q1, ..., Q8]": lambda v: isinstance(v, list) and len(v) == 2 * len(ARM_JOINTS) and all(map(is_number, v)),
    "[[A, B], ...]": lambda v: (isinstance(v, list)
                                and all(isinstance(p, list) and len(p) == 2 and all(map(is_number, p)) for p in v)),
    "Number": is_number,
    "0 or 1": lambda v: type(v) is int and v in (0, 1),
    "true or false": lambda v: isinstance(v, bool),
}
"""Each value shape of the page's table of values, as a test of a logged value."""


def shape_of(cell: str) -> str:
    shape = name_of(cell)
    assert shape in SHAPES, (f"docs/simulation.md gives the value {shape!r}, which its table of values "
                             f"does not define; write one of {', '.join(SHAPES)}")
    return shape


# -- the run ----------------------------------------------------------------------------------


@dataclass
class Recorded:
    """What one round of table setting and a tagged plan after it logged, and the world's bodies."""

    events: list[tuple]
    fluents: list[str]
    objects: list[str]
    furniture: list[str]

    def tasks(self) -> dict[int, tuple]:
        return {e[2]: e for e in self.events if e[0] == "task_begin"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    load_spec(bundled_spec("navigation_time"))
    store = ExperienceStore(tmp_path_factory.mktemp("simulation_docs"))
    session = open_session(RUN, SEED, store)  # the demo's world, executor, robot and observer
    memory = MemorySink()
    session.executor.events.add_sink(memory)  # before the first batch: the robot's fluents at 0 s too
    try:
        # from the door every piece is out of reach: a grip and its pick_up fail, the arm is tucked again
        with pytest.raises(ObjectOutOfReach):
            session.executor.run(pick_up(session.robot, "fork", "left"))
        table_setting(session, SEED, rounds=1)
        # the pieces are on the table now: the step only opens its tags
        session.executor.run(lay_the_table(session.robot, SEED, ("cup",)))
        session.executor.events.flush()
        return Recorded(list(memory.events), sorted(session.executor.fluents),
                        sorted(session.world.objects), sorted(session.world.furniture))
    finally:
        session.close()
        store.close()


# -- what the log shows is on the page ----------------------------------------------------------


def test_every_task_the_run_logs_is_on_the_page(page: Page, recorded: Recorded):
    listed = {"routine": page.names("Routines"), "goal": page.names("Goals"), "tag": page.names("Tagged blocks"),
              "plan": page.names("Plans at the top")}
    headings = {"routine": "Routines", "goal": "Goals", "tag": "Tagged blocks", "plan": "Plans at the top"}
    seen = {(e[4], e[5]) for e in recorded.events if e[0] == "task_begin"}
    for kind, name in sorted(seen):
        assert name in listed[kind], (f"the run logs the {kind} {name}, which docs/simulation.md does not list "
                                      f"under '{headings[kind]}': add a row for it")
    # the round ran what the page says a round runs
    assert {name for kind, name in seen if kind == "routine"} == {"go2pose", "pick_up", "grip", "put_down", "drop"}
    assert {(kind, name) for kind, name in seen if kind != "routine"} == {
        ("plan", "set_the_table"), ("plan", "main"), ("goal", "entity_at_place"),
        ("tag", "lay_the_table"), ("tag", "set_cup")}


def test_every_task_the_run_logs_runs_inside_a_task_whose_row_says_so(page: Page, recorded: Recorded):
    inside = {name_of(row[first]): set(names_in(row["runs inside it"]))
              for heading, first in (("Routines", "routine"), ("Goals", "goal")) for row in page.table(heading)}
    tasks = recorded.tasks()
    pairs = {(tasks[task[3]][5], task[5]) for task in tasks.values()
             if task[3] is not None and tasks[task[3]][4] in ("routine", "goal")}
    assert pairs >= {("entity_at_place", "go2pose"), ("pick_up", "grip"), ("put_down", "drop")}
    for parent, child in sorted(pairs):
        assert child in inside[parent], (f"the run logs {child} inside {parent}; docs/simulation.md does not name it "
                                         f"in the row's 'runs inside it'")


def test_every_argument_and_local_the_run_logs_is_on_the_page_in_its_shape(page: Page, recorded: Recorded):
    rows = variables(page)
    tasks = recorded.tasks()
    logged = [(task[5], name, "arg", value) for task in tasks.values() for name, value in task[6]]
    logged += [(tasks[e[2]][5], e[3], "local", e[4]) for e in recorded.events if e[0] == "local"]
    assert {(task, name, as_) for task, name, as_, _ in logged} >= {
        ("go2pose", "goal", "arg"), ("grip", "object_pose", "local"), ("pick_up", "grasped", "local"),
        ("drop", "destination", "local"), ("entity_at_place", "source", "arg")}
    for task, name, as_, value in logged:
        row = rows.get((task, name))
        assert row is not None, (f"the run logs the {'argument' if as_ == 'arg' else 'local'} {name} of {task}, "
                                 f"which docs/simulation.md does not list under 'Arguments and local variables'")
        assert row["as"] == as_, f"docs/simulation.md says {name} of {task} is logged as {row['as']}; it is {as_}"
        shape = shape_of(row["value"])
        assert SHAPES[shape](value), f"{name} of {task} was logged as {value!r}, not as {shape} as the page says"


def test_every_fluent_the_run_logs_is_on_the_page_in_its_shape(page: Page, recorded: Recorded):
    rows = {name_of(row["fluent"]): row for row in page.table("Fluents")}
    changes = [(e[2], e[3]) for e in recorded.events if e[0] == "fluent"]
    assert {name for name, _ in changes} == {"robot_pose", "arm_joints", "person_in_kitchen", "person_in_path"}
    for name, value in changes:
        assert name in rows, f"the run logs the fluent {name}, which docs/simulation.md does not list under 'Fluents'"
        shape = shape_of(rows[name]["value"])
        assert SHAPES[shape](value), f"the fluent {name} changed to {value!r}, not to {shape} as the page says"


def test_every_entity_the_run_carries_is_on_the_page(page: Page, recorded: Recorded):
    carried = {value for task in recorded.tasks().values() for name, value in task[6] if name == "entity"}
    assert carried == {"plate", "cup", "fork", "knife", "bowl"}
    assert carried <= set(page.names("Tableware"))


def test_every_failure_the_run_logs_is_on_the_page_for_its_task(page: Page, recorded: Recorded):
    may_fail = failures_column(page, "Routines", "routine") | failures_column(page, "Goals", "goal")
    tasks = recorded.tasks()
    outcomes = [(tasks[e[2]], e[3]) for e in recorded.events if e[0] == "task_end"]
    assert len(outcomes) == len(tasks)
    failed = {(task[5], outcome[1]) for task, outcome in outcomes if isinstance(outcome, tuple)}
    assert {("grip", "ObjectOutOfReach"), ("pick_up", "ObjectOutOfReach")} <= failed
    for task, outcome in outcomes:
        if isinstance(outcome, tuple) and task[4] in ("routine", "goal"):
            assert outcome[0] == "failed"
            assert outcome[1] in may_fail[task[5]], (f"{task[5]} failed with {outcome[1]}, which docs/simulation.md "
                                                     f"does not name in its row's 'may end failed with'")


# -- what the page lists is in the code ---------------------------------------------------------


async def _probe() -> None:
    """Only its wrapper matters: every routine shares the code of routine's wrapper."""


ROUTINE_CODE = routine(_probe).__code__


def simulation_modules() -> list[Any]:
    return [importlib.import_module(f"roll_sim.{info.name}") for info in pkgutil.iter_modules(roll_sim.__path__)]


def simulation_routines() -> dict[str, Any]:
    """Every routine a roll_sim module defines, by name."""
    found = {}
    for module in simulation_modules():
        for name, value in vars(module).items():
            if (inspect.isfunction(value) and value.__code__ is ROUTINE_CODE
                    and value.__wrapped__.__module__ == module.__name__):
                found[name] = value
    return found


def logged_parameters(function: Any) -> list[str]:
    """The parameters of a routine or goal plan that events carry: all but the robot."""
    return [name for name in inspect.signature(function).parameters if name != "robot"]


def locals_set(function: Any) -> set[str]:
    """The local variables a function sets with set_local, read from its syntax tree."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(function)))
    return {node.args[0].value for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "set_local"
            and node.args and isinstance(node.args[0], ast.Constant)}


def raised(function: Any) -> set[str]:
    """The classes a function raises itself (`raise Class(...)`), read from its syntax tree."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(function)))
    return {node.exc.func.id for node in ast.walk(tree)
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and isinstance(node.exc.func, ast.Name)}


def declared(page: Page, task: str, as_: str) -> list[str]:
    return [name for (t, name), row in variables(page).items() if t == task and row["as"] == as_]


def test_the_routines_on_the_page_are_those_of_the_simulation_with_their_arguments_and_locals(page: Page):
    routines = simulation_routines()
    rows = {name_of(row["routine"]): row for row in page.table("Routines")}
    assert set(rows) == set(routines), (f"docs/simulation.md lists the routines {sorted(rows)}; the simulation "
                                        f"defines {sorted(routines)}")
    for name, function in routines.items():
        assert name_of(rows[name]["module"]) == function.__wrapped__.__module__
        assert declared(page, name, "arg") == logged_parameters(function), f"the arguments of {name}"
        assert set(declared(page, name, "local")) == locals_set(function.__wrapped__), f"the locals {name} sets"
        assert raised(function.__wrapped__) <= set(names_in(rows[name]["may end failed with"])), f"what {name} raises"
        for inside in names_in(rows[name]["runs inside it"]):
            assert inside in routines, f"{name} runs {inside}, which is no routine"


def test_the_goals_on_the_page_are_the_simulations_goal_plans_with_their_arguments(page: Page):
    plans = {goal: plan for goal, plan in _goal_plans.items() if plan.__module__.startswith("roll_sim")}
    rows = {name_of(row["goal"]): row for row in page.table("Goals")}
    assert set(rows) == set(plans) == {"entity_at_place"}
    for goal, plan in plans.items():
        assert name_of(rows[goal]["plan"]) == f"{plan.__module__}.{plan.__qualname__}"
        assert declared(page, goal, "arg") == logged_parameters(plan)
        assert declared(page, goal, "local") == []


def test_every_task_of_the_table_of_variables_is_a_routine_or_a_goal(page: Page):
    tasks = set(page.names("Routines")) | set(page.names("Goals"))
    for task, name in variables(page):
        assert task in tasks, f"docs/simulation.md lists {name} of {task}, which is neither a routine nor a goal"


def test_the_tags_on_the_page_are_those_the_plans_open(page: Page):
    executor = Executor()  # a stove needs an executor for its fluents, no world
    pasta = [step.name for step in PastaPlan(None, SEED, Stove(executor)).steps()]
    table = [step.name for step in TableSetting(None, SEED).steps()]
    opened = [*interleaving.PLANS, *pasta, *table, interleaving.INTERLEAVED, interleaving.RETURN_STEP]
    assert sorted(page.names("Tagged blocks")) == sorted(opened)
    for row in page.table("Tagged blocks"):
        where = name_of(row["plan"])
        module, _, attribute = where.rpartition(".")
        assert hasattr(importlib.import_module(module), attribute), f"the tag {row['tag']}: no {where}"
    plans = {name_of(row["tag"]): name_of(row["plan"]) for row in page.table("Tagged blocks")}
    assert all(plans[name] == "roll_sim.plans.PastaPlan" for name in pasta)
    assert all(plans[name] == "roll_sim.plans.TableSetting" for name in table)


def test_the_plan_tasks_on_the_page_are_named_so_by_the_code(page: Page, recorded: Recorded):
    run_plans = {e[5] for e in recorded.events if e[0] == "task_begin" and e[4] == "plan"}  # the demo's and main
    default = inspect.signature(Executor.run).parameters["name"].default
    assert default in run_plans
    assert set(page.names("Plans at the top")) == {
        *run_plans, plan_function("table-setting", 1)[0], plan_function("pasta", 1)[0]}


def test_the_fluents_on_the_page_are_those_the_robot_and_the_stove_create(page: Page, recorded: Recorded):
    stove = Executor()
    Stove(stove)
    rows = {name_of(row["fluent"]): name_of(row["set by"]) for row in page.table("Fluents")}
    assert set(rows) == set(recorded.fluents) | set(stove.fluents)
    assert {name for name, by in rows.items() if by == "roll_sim.robot.Robot"} == set(recorded.fluents)
    assert {name for name, by in rows.items() if by == "roll_sim.plans.Stove"} == set(stove.fluents)


def test_the_values_the_page_defines_are_the_shapes_this_test_checks(page: Page):
    assert page.names("Values and units") == list(SHAPES)
    for row in [*page.table("Arguments and local variables"), *page.table("Fluents")]:
        shape_of(row["value"])


def numbers(text: str) -> list[float]:
    return [float(n) for n in re.findall(r"-?\d+(?:\.\d+)?", text)]


def test_the_kitchen_on_the_page_is_the_worlds(page: Page, recorded: Recorded):
    tableware = {name_of(row["entity"]): row for row in page.table("Tableware")}
    assert list(tableware) == list(TABLEWARE)
    for name, (shape, size, mass, _) in TABLEWARE.items():
        assert tableware[name]["shape"] == shape and numbers(tableware[name]["size (m)"]) == list(size)
        assert float(tableware[name]["mass (kg)"]) == mass
    assert sorted(page.names("Objects on the table")) == recorded.objects
    assert sorted(page.names("Furniture and walls")) == recorded.furniture
    surfaces = {name_of(row["surface"]): row for row in page.table("Surfaces")}
    assert list(surfaces) == list(SURFACES)
    for name, surface in SURFACES.items():
        row = surfaces[name]
        assert numbers(row["x"]) + numbers(row["y"]) + numbers(row["top"]) == [
            surface.x0, surface.x1, surface.y0, surface.y1, surface.top]
    places = {name_of(row["place"]): numbers(row["pose"]) for row in page.table("Places")}
    assert list(places) == list(PLACES)
    for name, pose in PLACES.items():
        assert places[name] == pytest.approx([pose.x, pose.y, pose.theta], abs=1e-4), f"the place {name}"
    assert page.names("The robot") == [*ARMS, *ARM_JOINTS, *WHEELS]


def test_the_failure_classes_on_the_page_are_the_plan_failures_of_the_code(page: Page):
    def subclasses(cls: type) -> list[type]:
        return [cls, *(sub for child in cls.__subclasses__() for sub in subclasses(child))]

    simulation_modules()  # every class defined
    classes = {cls.__name__: cls for cls in subclasses(PlanFailure)
               if cls.__module__.startswith(("roll_sim", "roll_exec"))}
    rows = {name_of(row["class"]): name_of(row["module"]) for row in page.table("Failure classes")}
    assert rows == {name: cls.__module__ for name, cls in classes.items()}
    may_fail = failures_column(page, "Routines", "routine") | failures_column(page, "Goals", "goal")
    for task, names in may_fail.items():
        assert names <= set(rows), f"{task} may end failed with {sorted(names - set(rows))}: no such failure class"


# -- the examples -------------------------------------------------------------------------------


def recorded_points(spec_text: str) -> dict[str, set[tuple[str, str]]]:
    """For each raw experience of a spec text, the (phase, name) of its root's begin, end and
    during data, read by Prolog's own reader."""
    # janus answers every variable not named _X: only Ps is an answer
    goal = ("open_string(S, _In), "
            "call_cleanup(findall(_P, ( repeat, read_term(_In, _T, []), ( _T == end_of_file -> !, fail ; true ), "
            "_T = raw_experience(_N, anonymous_automaton(_Items), _), member(_Item, _Items), "
            "_Item =.. [_Phase, _Pairs], memberchk(_Phase, [begin, end, during]), member(_V = _, _Pairs), "
            "format(atom(_P), '~w ~w ~w', [_N, _Phase, _V]) ), Ps), close(_In))")
    points: dict[str, set[tuple[str, str]]] = {}
    for point in prolog().query_once(goal, {"S": spec_text})["Ps"]:
        experience, phase, name = point.split()
        points.setdefault(experience, set()).add((phase, name))
    return points


def kept_points(experience: str) -> set[tuple[str, str]]:
    """The (phase, name) of the data the kept episodes of an experience hold in the examples' run."""
    goal = ("atom_string(_Exp, ExpS), atom_string(_Run, RunS), roll:episode(_Exp, _E), roll:episode_run(_E, _Run), "
            "roll:episode_kept(_E), roll:episode_value(_E, Phase, Name, _V)")
    return {(a["Phase"], a["Name"]) for a in prolog().query(goal, {"ExpS": experience, "RunS": EXAMPLES_RUN})}


def test_the_examples_load_and_find_their_episodes_with_their_data_in_the_run(page: Page, recorded: Recorded,
                                                                              tmp_path: Path):
    text = "\n".join(page.prolog_blocks(EXAMPLES))
    spec = tmp_path / "simulation_examples.pl"
    spec.write_text(text, encoding="utf-8")
    assert check_specs([spec]) == []
    load_spec(spec)
    points = recorded_points(text)
    assert len(points) == 11  # one or more for each kind of anchor
    observer = Observer(EXAMPLES_RUN, sorted(points), ExperienceStore(tmp_path), retention=None)
    PrologEventStore(EXAMPLES_RUN).write_batch(recorded.events)  # the same run, observed afterwards
    observer.collect(complete=True)
    load_question_api()
    for experience, declared_points in points.items():
        counts = observer.counts[experience]
        assert counts.kept >= 1, f"the example {experience} of docs/simulation.md kept no episode of the run"
        missing = declared_points - kept_points(experience)
        assert not missing, f"no kept episode of the example {experience} holds {sorted(missing)}"
    # the grip that failed out of reach is kept and marked by the reaction its failure class chose
    assert ("end", "out_of_reach") in kept_points("grip_reach_exp")
