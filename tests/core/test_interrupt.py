"""The signal handling of a run (flutter_casadi.core.interrupt), with real signals to this process."""

import os
import signal

import pytest

from flutter_casadi.core import interrupt


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_in_a_deferred_block_is_recorded_and_raised_after_it(signum):
    """Inside handling() a first signal raises at once; inside deferred() it is only recorded, and
    check() after the block raises it (where no library lock can be left held)."""
    with interrupt.handling():
        with interrupt.deferred():
            os.kill(os.getpid(), signum)
            assert interrupt.requested() == signum  # the handler ran, and raised nothing
        assert interrupt.stopping()
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
        assert interrupt.exit_code() == 128 + signum
    assert signal.getsignal(signum) is not None  # handlers restored after both blocks


def test_ctrl_c_outside_handling_is_deferred_too():
    """A script's Ctrl-C (Python's own handler) is deferred the same way; the handler is restored."""
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)  # (ignored in a background job)
    try:
        with interrupt.handling():  # starts from no signal recorded
            pass
        with interrupt.deferred():
            os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
        with interrupt.handling():  # leave no signal recorded for other tests
            pass
    finally:
        signal.signal(signal.SIGINT, inherited)
