"""Runs that cannot hang the test suite: a function called in a child process with a time
limit.

A hybrid model that chatters or whose event iteration never settles would block the
process it runs in; a test runs it here instead and fails with a message when the limit
passes (the child is killed) or when the child dies (a crash).
"""

import multiprocessing
import traceback

__all__ = ["Hang", "Crash", "run_bounded"]


class Hang(AssertionError):
    """The call did not return within its time limit."""


class Crash(AssertionError):
    """The child process died without returning (a segfault, an abort)."""


def _child(conn, fn, args, kwargs):
    try:
        conn.send(("ok", fn(*args, **kwargs)))
    except BaseException as exc:   # every outcome goes back to the parent
        conn.send(("raised", (exc, traceback.format_exc())))
    finally:
        conn.close()


def run_bounded(fn, *args, timeout=60.0, **kwargs):
    """``fn(*args, **kwargs)`` in a forked child process, at most ``timeout`` seconds.

    Returns what ``fn`` returns (it must be picklable); re-raises what it raised (the
    child's traceback is attached as a note). Raises :class:`Hang` when the limit passes
    and :class:`Crash` when the child dies.
    """
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, fn, args, kwargs), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            raise Hang(f"{getattr(fn, '__name__', fn)}{args} did not finish within "
                       f"{timeout:g} s")
        try:
            status, value = parent.recv()
        except EOFError:
            proc.join(5)
            raise Crash(f"{getattr(fn, '__name__', fn)}{args} died (exit code "
                        f"{proc.exitcode})") from None
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join(5)
        parent.close()
    if status == "raised":
        exc, text = value
        exc.add_note(f"in the child process:\n{text}")
        raise exc
    return value
