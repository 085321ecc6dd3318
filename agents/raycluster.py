"""Ray for ``irw-eval --backend ray`` and ``irw-sweep``: the optional extra, the cluster address,
one Ray session per command.

* :func:`require_ray` -- ``ray`` (and ``ray.tune``) or :class:`~agents.sb3io.MissingExtraError`
  naming ``pip install "irw_gym[ray]"`` (one line; the CLIs exit with code 2). Nothing else of
  irw_gym or agents imports Ray.
* :func:`check_address` -- ``--address``: ``auto`` (the cluster started on this machine with
  ``ray start --head``) or ``HOST:PORT`` (the head node's address, printed by ``ray start
  --head``), checked before any compute; :func:`probe_address`
  refuses a ``HOST:PORT`` nobody listens on within a few seconds (``ray.init`` would wait for
  minutes).
* :func:`session` -- a connected Ray for the duration of a command: an already initialised Ray
  is used as it is (the tests' shared cluster); without ``address`` a new local Ray on this
  machine's cores (no dashboard, warnings and errors only); with ``address`` the running
  cluster. Only a Ray the command started is shut down at its end.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import socket
from typing import Iterator

from agents.sb3io import MissingExtraError

RAY_EXTRA_HINT = 'pip install "irw_gym[ray]"'
_HOST_PORT = re.compile(r"^(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})$")


class RayConnectError(ValueError):
    """No Ray cluster at the given address (the CLIs exit with code 2, before any run)."""


def require_ray(what: str, tune: bool = False, optuna: bool = False):
    """The ``ray`` module (with ``ray.tune`` imported when ``tune``, and ``optuna`` checked when
    ``optuna``), or MissingExtraError (one line)."""
    mods = ("ray",) + (("ray.tune",) if tune else ()) + (("optuna",) if optuna else ())
    for mod in mods:
        try:
            __import__(mod)
        except ImportError:
            raise MissingExtraError(f"{what} needs the 'ray' extra ({mod} is not installed): {RAY_EXTRA_HINT}") from None
    import ray

    return ray


def check_address(text: str | None, flag: str = "--address") -> str | None:
    """``text`` if it is ``auto`` or ``HOST:PORT`` (port 1-65535); ValueError otherwise."""
    if text is None:
        return None
    text = text.strip()
    if text == "auto":
        return text
    m = _HOST_PORT.match(text)
    if not m or not 1 <= int(m.group(2)) <= 65535:
        raise ValueError(f"{flag} {text!r}: expected 'auto' or HOST:PORT (the head node's address, port 1-65535)")
    return text


def probe_address(address: str | None, timeout_s: float = 5.0, flag: str = "--address") -> None:
    """RayConnectError unless something accepts a TCP connection at ``HOST:PORT`` within ``timeout_s``
    (``auto`` and None are left to Ray)."""
    if address in (None, "auto"):
        return
    m = _HOST_PORT.match(address)
    host, port = m.group(1).strip("[]"), int(m.group(2))
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise RayConnectError(f"{flag} {address}: no Ray cluster answers there ({exc.strerror or exc}); start one "
                              "with 'ray start --head' and give the address it prints") from None


@contextlib.contextmanager
def session(address: str | None = None, num_cpus: int | None = None,
            object_store_memory: int | None = None) -> Iterator[object]:
    """Ray, connected for the block (module docstring); yields the ``ray`` module.

    ``num_cpus`` / ``object_store_memory`` [bytes] size a new local Ray (default: the machine's
    cores, Ray's default store); they are ignored when connecting to a cluster."""
    ray = require_ray("the Ray backend")
    probe_address(address)
    if ray.is_initialized():
        yield ray
        return
    kwargs = {"logging_level": logging.WARNING, "log_to_driver": True}
    if address is None:
        kwargs.update(num_cpus=num_cpus or os.cpu_count(), object_store_memory=object_store_memory,
                      include_dashboard=False)
    else:
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except ConnectionError as exc:
        raise RayConnectError(f"--address {address}: {str(exc).splitlines()[0]}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def cluster_cpus() -> int:
    """CPUs of the connected Ray cluster (all nodes)."""
    import ray

    return int(ray.cluster_resources().get("CPU", 0))
