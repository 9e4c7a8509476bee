"""The BehaviorTree.CPP v4 control nodes that py_trees has no node for, with BT.CPP's semantics:
:class:`SequenceWithMemory` and :class:`Parallel` (counts of successes and failures).  The
others map onto py_trees' own composites and decorators (``ppsframework.actions.tree_xml.CONTROLS``)."""
from __future__ import annotations

import typing

import py_trees
from py_trees.common import Status


class SequenceWithMemory(py_trees.composites.Sequence):
    """BT.CPP's ``SequenceWithMemory``: a sequence that, ticked again after a child failed,
    resumes at that child instead of starting over (a halt from above still starts over)."""

    def __init__(self, name: str, children: list | None = None):
        super().__init__(name, memory=True, children=children)

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status == Status.FAILURE and self.current_child is not None:
            self.status = Status.RUNNING  # py_trees' memory then resumes at the current (failed) child
        yield from super().tick()


class Parallel(py_trees.composites.Composite):
    """BT.CPP's ``Parallel``: every child not yet finished is ticked, in order; SUCCESS once
    ``success_count`` children have succeeded, FAILURE once ``failure_count`` have failed or
    success can no longer be reached (a count of -1: all children), then the children still
    running are halted.  A finished child is not ticked again until the parallel starts anew."""

    def __init__(self, name: str, success_count: int = -1, failure_count: int = 1, children: list | None = None):
        super().__init__(name, children=children)
        self.success_count = int(success_count)
        self.failure_count = int(failure_count)
        self._finished: dict = {}

    def _needed(self, count: int) -> int:
        return len(self.children) + count + 1 if count < 0 else count

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self._finished = {}
            self.current_child = None
            self.initialise()
        need_s, need_f = self._needed(self.success_count), self._needed(self.failure_count)
        new_status = Status.RUNNING
        for child in self.children:
            if id(child) in self._finished:
                continue
            yield from child.tick()
            self.current_child = child
            if child.status in (Status.SUCCESS, Status.FAILURE):
                self._finished[id(child)] = child.status
            done = list(self._finished.values())
            successes, failures = done.count(Status.SUCCESS), done.count(Status.FAILURE)
            if successes >= need_s:
                new_status = Status.SUCCESS
                break
            if failures >= need_f or len(self.children) - failures < need_s:
                new_status = Status.FAILURE
                break
        if not self.children:
            new_status = Status.SUCCESS
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        for child in self.children:
            if child.status == Status.RUNNING:
                child.stop(Status.INVALID)
        self._finished = {}
        super().stop(new_status)
