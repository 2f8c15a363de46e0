"""A check that a ``--scheduler`` address is a Dask scheduler that answers, before dask.distributed is handed it.

dask.distributed's client connects within its timeout, then waits for the scheduler's handshake without a
bound (a listener that accepts and never answers hangs the run), and reads any first 8 bytes as the length
of a message to allocate (a listener of another protocol reads as "out of memory"). :func:`probe_scheduler`
bounds both and says which it was.
"""

from __future__ import annotations

__all__ = ["SchedulerError", "probe_scheduler"]


class SchedulerError(ValueError):
    """The Dask scheduler given cannot be used (unreachable, not a Dask scheduler, or dask.distributed missing)."""


#: The largest first message a Dask scheduler sends on a connection [bytes] (its handshake is a few hundred).
_HANDSHAKE_MAX = 2**20


def probe_scheduler(address: str, timeout: float) -> None:
    """SchedulerError unless the ``tcp://host:port`` at ``address`` answers as a Dask scheduler does: it
    accepts a connection and sends its handshake at once (8 bytes of length, then at most
    :data:`_HANDSHAKE_MAX` bytes), each within ``timeout`` s. dask.distributed itself waits for that
    handshake without a bound, and takes any 8 bytes as a length to allocate. Other schemes pass unprobed."""
    import socket
    import struct
    from urllib.parse import urlsplit

    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme != "tcp":
        return
    try:
        host, port = url.hostname, url.port
    except ValueError:
        raise SchedulerError(f"--scheduler {address!r}: the port is not a number (tcp://host:8786)") from None
    if not host or port is None:
        raise SchedulerError(f"--scheduler {address!r}: give host and port, e.g. tcp://host:8786")
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = b""
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    raise SchedulerError(f"--scheduler {address} is not a Dask scheduler: it closed the connection "
                                         f"without a handshake")
                head += chunk
    except socket.timeout:
        raise SchedulerError(f"--scheduler {address} accepts a connection but does not answer within {timeout:g} s: "
                             f"not a Dask scheduler, or one that is stuck") from None
    except OSError as exc:
        raise SchedulerError(f"--scheduler {address}: the Dask scheduler is unreachable within {timeout:g} s: "
                             f"{exc.strerror or exc}") from None
    (n,) = struct.unpack("<Q", head)
    if not 0 < n <= _HANDSHAKE_MAX:
        raise SchedulerError(f"--scheduler {address} is not a Dask scheduler: its first bytes are no Dask "
                             f"handshake")
