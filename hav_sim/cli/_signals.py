"""SIGTERM and SIGHUP stop ``hav-sim`` the way Ctrl-C does, so that an open log is closed with its footer."""

from __future__ import annotations

import signal


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP (kill, timeout, a closed terminal, a container stop).

    A KeyboardInterrupt, so that it unwinds exactly like Ctrl-C: every open log is closed
    with its footer and marked incomplete on the way out.
    """

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


#: Set by the first stop signal of a command (cleared by ``main``): what came, not the handlers' state,
#: which an inherited SIG_IGN (``nohup``) would mimic.
STOPPED: list[int] = []


def _on_signal(signum, frame) -> None:
    from hav_sim.io import mcap_log

    STOPPED.append(signum)
    for sig in _SIGNALS:  # a second signal must not interrupt the log's closing
        signal.signal(sig, signal.SIG_IGN)
    mcap_log.interrupt(KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum))


_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
