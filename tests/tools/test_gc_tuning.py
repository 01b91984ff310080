"""The run's garbage-collector settings (tools.runtime.gc_tuning): in force within the block,
undone after it, and cycles are still collected."""
import gc
import weakref

from tools.runtime.gc_tuning import RUN_GEN0_THRESHOLD, run_gc


class _Node:
    pass


def test_run_gc_raises_the_young_threshold_freezes_and_restores():
    before = gc.get_threshold()
    frozen_before = gc.get_freeze_count()
    with run_gc():
        assert gc.get_threshold() == (RUN_GEN0_THRESHOLD, *before[1:])
        assert gc.get_freeze_count() > frozen_before   # what was alive at the start is frozen
    assert gc.get_threshold() == before
    assert gc.get_freeze_count() == 0


def test_cycles_made_in_the_block_are_still_collected():
    with run_gc():
        a, b = _Node(), _Node()
        a.other, b.other = b, a          # a reference cycle: only the collector frees it
        gone = weakref.ref(a)
        del a, b
        gc.collect()
        assert gone() is None


def test_the_block_is_undone_when_the_run_fails():
    before = gc.get_threshold()
    try:
        with run_gc():
            raise RuntimeError("a run that fails")
    except RuntimeError:
        pass
    assert gc.get_threshold() == before and gc.get_freeze_count() == 0
