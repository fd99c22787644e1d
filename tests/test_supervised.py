"""Calls made in a supervised child process (runs/supervised.py): answers come back, and a child
that raises, exits, crashes, hangs or answers with a class of another package is one exception
here, with the child's whole process group gone."""

import os
import pickle
import signal
import time

import pytest

from seater_bench.runs.supervised import (
    CallFailed,
    ChildDied,
    ChildTimedOut,
    Supervised,
    _Trusted,
    ended_how,
)

pytestmark = pytest.mark.slow  # each test starts a Python child (a second or so on a loaded machine)


def _alive(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


@pytest.fixture
def supervised():
    child = Supervised()
    yield child
    child.close()


def test_an_answer_comes_back_and_the_child_is_kept(supervised):
    first = supervised.call(os.getpid)
    assert first != os.getpid() and supervised.call(os.getpid) == first
    assert supervised.call(divmod, 7, 3) == (2, 1)


def test_what_the_callee_raises_comes_back_as_one_line_of_text(supervised):
    message = r"^ZeroDivisionError: integer division or modulo by zero$"
    with pytest.raises(CallFailed, match=message) as caught:
        supervised.call(divmod, 1, 0)
    assert caught.value.kind == "other"
    assert supervised.call(divmod, 4, 2) == (2, 0)  # the same child answers on


def test_a_child_that_exits_or_crashes_is_child_died_and_the_next_call_starts_another(supervised):
    first = supervised.call(os.getpid)
    with pytest.raises(ChildDied, match="exited with code 7"):
        supervised.call(os._exit, 7)
    with pytest.raises(ChildDied, match="killed by SIGSEGV"):
        supervised.call(os.kill, supervised.call(os.getpid), signal.SIGSEGV)
    assert supervised.call(os.getpid) not in (first, os.getpid())


def test_a_call_past_its_deadline_kills_the_child_and_its_group(supervised):
    pid = supervised.call(os.getpid)
    started = time.monotonic()
    with pytest.raises(ChildTimedOut):
        supervised.call(time.sleep, 60, deadline_s=1.0)
    assert time.monotonic() - started < 10 and not _alive(pid)


def test_an_answer_naming_a_foreign_class_is_not_unpickled():
    with pytest.raises(pickle.UnpicklingError, match="not ours"):
        import io

        _Trusted(io.BytesIO(pickle.dumps(pytest.raises))).load()
    assert _Trusted(__import__("io").BytesIO(pickle.dumps({"a": [1.0, (2, "x")]}))).load() == {
        "a": [1.0, (2, "x")]
    }


def test_exit_statuses_in_words():
    assert ended_how(3) == "exited with code 3"
    assert ended_how(-signal.SIGKILL) == "was killed by SIGKILL"
    assert ended_how(-200) == "was killed by signal 200"
