"""The structure of a plan: its tagged blocks and the routines and goals they call.

The structure is read from a run, not from the code: the plan runs under an executor whose
event log also goes to memory (`record_structure`), and its task tree, the events'
`task_begin`s with their parents and kinds, says which blocks the plan's tag holds and which
routines and goals ran inside each. A run sees what the code does however it is written: calls
through helper functions (a block calls `fetch`, which calls `navigate`, which calls the
routine `go2pose`), goals achieved by a plan found at run time, retries after a failure, and
block names made at run time (`set_{piece}`). What a run cannot show is a branch it did not
take; the structure of several runs together (`PlanStructure.merged`) shows every branch any
of them took.

`structure_of_log(events, plan)` reads a recorded event list (a MemorySink's, or a log read
back from MCAP) the same way.
"""

from __future__ import annotations

from collections.abc import Coroutine, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from .events import Event, MemorySink
from .executor import Executor

TAG, ROUTINE, GOAL = "tag", "routine", "goal"


@dataclass(frozen=True)
class SubPlan:
    """A sub-plan by name and kind: a tagged block (``tag``), a routine or a goal."""

    name: str
    kind: str


@dataclass(frozen=True)
class Block:
    """A tagged block of a plan and the routines and goals that ran inside it, each once, in the
    order they first began."""

    name: str
    calls: tuple[SubPlan, ...]


@dataclass(frozen=True)
class PlanStructure:
    """The blocks of the plan tagged ``plan``, in the order they first ran."""

    plan: str
    blocks: tuple[Block, ...]

    def subplans(self) -> list[SubPlan]:
        """Every sub-plan once: the blocks, then the routines and goals they call."""
        return _unique([SubPlan(block.name, TAG) for block in self.blocks]
                       + [call for block in self.blocks for call in block.calls])

    def merged(self, other: PlanStructure) -> PlanStructure:
        """The structure of both runs of the same plan: every block either ran, each with every
        call it made in either, in the order first seen."""
        if other.plan != self.plan:
            raise ValueError(f"cannot merge the structure of {other.plan!r} into that of {self.plan!r}")
        calls: dict[str, list[SubPlan]] = {}
        for block in (*self.blocks, *other.blocks):
            calls.setdefault(block.name, []).extend(block.calls)
        return PlanStructure(self.plan, tuple(Block(name, tuple(_unique(found))) for name, found in calls.items()))


def all_subplans(structures: Iterable[PlanStructure]) -> list[SubPlan]:
    """The sub-plans of several plans, each once: first every plan's blocks, then the routines
    and goals."""
    structures = list(structures)
    blocks = [SubPlan(block.name, TAG) for structure in structures for block in structure.blocks]
    calls = [call for structure in structures for block in structure.blocks for call in block.calls]
    return _unique(blocks + calls)


def structure_of_log(events: Iterable[Event], plan: str) -> PlanStructure:
    """The structure of the plan tagged ``plan`` in a recorded run: the tags directly inside its
    tag (over every run of it in the log), each with the routines and goals below it."""
    begins = [event for event in events if event[0] == "task_begin"]
    parent = {event[2]: event[3] for event in begins}
    kind_name = {event[2]: (event[4], event[5]) for event in begins}
    roots = {task for task, (kind, name) in kind_name.items() if kind == TAG and name == plan}
    if not roots:
        found = sorted({name for kind, name in kind_name.values() if kind == TAG})
        raise LookupError(f"no block tagged {plan!r} ran; the tags that ran: {', '.join(found) or 'none'}")
    block_of: dict[int, int] = {}  # task -> the block of the plan it ran in
    order: list[int] = []
    calls: dict[int, list[SubPlan]] = {}
    for event in begins:  # in time order, so a task's parent has begun before it
        task, up = event[2], event[3]
        kind, name = kind_name[task]
        if up in roots and kind == TAG:
            block_of[task] = task
            order.append(task)
            calls[task] = []
        elif up in block_of:
            block_of[task] = block_of[up]
            if kind in (ROUTINE, GOAL):
                calls[block_of[task]].append(SubPlan(name, kind))
    structure = PlanStructure(plan, ())
    for task in order:
        block = Block(kind_name[task][1], tuple(_unique(calls[task])))
        structure = structure.merged(PlanStructure(plan, (block,)))
    return structure


def record_structure(executor: Executor, plan: Coroutine[Any, Any, Any], tags: Sequence[str],
                     name: str = "main") -> list[PlanStructure]:
    """Runs ``plan`` in ``executor`` with its events also kept in memory, and returns the
    structure of each block tagged one of ``tags`` that ran in it."""
    memory = MemorySink()
    executor.events.add_sink(memory)
    executor.run(plan, name=name)
    executor.events.flush()
    return [structure_of_log(memory.events, tag) for tag in tags]


def _unique(items: Iterable[Any]) -> list[Any]:
    return list(dict.fromkeys(items))
