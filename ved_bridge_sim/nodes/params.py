# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Parameter declaration with descriptors, and what every node's ``main`` shares.

Every parameter carries a description ending in its unit, a range where it has one and
``read_only`` for structural settings; live ones are validated by the node's on-set callback.
"""

from __future__ import annotations

import faulthandler
import gc
import re
import signal
import sys
from typing import Any, Callable, Iterator, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import (InvalidHandle, InvalidParameterTypeException,
                              InvalidParameterValueException, NameValidationException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..config_files import config_dir, resolve_config_file  # noqa: F401 (the nodes' rule)

# What a node may raise while it starts from bad input: a parameter, a file (unreadable: OSError,
# invalid: ValueError), a topic or node name (NameValidationException), rcl refusing something
# (RCLError). Each ends the start with one line and exit code 1.
STARTUP_ERRORS = (ValueError, ParameterException, InvalidParameterValueException,
                  InvalidParameterTypeException, NameValidationException, OSError, RCLError,
                  MemoryError)
EXIT_STARTUP_ERROR = 1
MESSAGE_CHARS = 400


def declare(node: Node, name: str, default: Any, description: str, *,
            value_range: Optional[tuple[float, float]] = None, read_only: bool = False,
            constraints: str = '') -> Any:
    """
    Declare one parameter with a descriptor and return its value.

    ``value_range`` becomes a ``floating_point_range`` for floats and an ``integer_range``
    for ints (both inclusive); rclpy then rejects values outside it, at start and at run time.

    """
    descriptor = ParameterDescriptor(name=name, description=description, read_only=read_only,
                                     additional_constraints=constraints)
    if value_range is not None:
        lo, hi = value_range
        if isinstance(default, bool):
            raise TypeError('a bool parameter has no range')
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if isinstance(default, Parameter.Type):
        return _declare_empty_array(node, name, default, descriptor)
    return node.declare_parameter(name, default, descriptor).value


EMPTY_ARRAY_TYPES = (Parameter.Type.BOOL_ARRAY, Parameter.Type.INTEGER_ARRAY,
                     Parameter.Type.DOUBLE_ARRAY, Parameter.Type.STRING_ARRAY)


def _declare_empty_array(node: Node, name: str, kind: Parameter.Type,
                         descriptor: ParameterDescriptor) -> list:
    """
    Declare an array parameter whose default is the empty array of type ``kind``.

    rclpy cannot declare a typed empty array: given only its type, the parameter stays unset,
    and one unset parameter empties every get_parameters answer (``ros2 param dump``, the
    recorder). So it is declared writable, set to the typed empty array when nothing else was
    given, and read-only is kept by an on-set callback rejecting later changes.
    """
    if kind not in EMPTY_ARRAY_TYPES:
        raise TypeError(f'{name}: only array parameters may be declared by type, got {kind}')
    read_only = descriptor.read_only
    descriptor.read_only = False
    value = node.declare_parameter(name, kind, descriptor).value
    if value is None:
        node.set_parameters([Parameter(name, kind, [])])
        value = []
    if read_only:
        def keep(parameters: list[Parameter]) -> SetParametersResult:
            if any(p.name == name for p in parameters):
                return reject(f'{name} is read at start: restart the node to change it')
            return accept()

        node.add_on_set_parameters_callback(keep)
    return list(value)


def accept(reason: str = '') -> SetParametersResult:
    """Return a successful on-set result."""
    return SetParametersResult(successful=True, reason=reason)


def reject(reason: str) -> SetParametersResult:
    """Return a rejected on-set result carrying its reason."""
    return SetParametersResult(successful=False, reason=reason)


def run_node(factory: Callable[[], Node], name: str,
             args: Optional[Sequence[str]] = None, *,
             stop_requested: Optional[Callable[[Node], bool]] = None,
             after_spin: Optional[Callable[[SingleThreadedExecutor, Node], int]] = None) -> int:
    """
    Run the ``main`` of every node: init, build, spin, clean exit on Ctrl-C or SIGTERM.

    A node that cannot start (a bad or unreadable ``--params-file``, a bad parameter, file or
    topic name) logs one line, ``cannot start: <reason>``, and returns 1. A Ctrl-C or SIGTERM
    at any point of the start (while rcl parses the arguments, while the node loads its
    scenario) ends it cleanly with 0, as one during the spin does.

    The clean-up after the spin is bounded: one stuck for TEARDOWN_LIMIT_S (Fast DDS 2.14 can
    deadlock destroying a participant, :func:`stuck_in_rcl_teardown`) prints every thread's
    traceback and exits with 1 (``faulthandler``), instead of hanging until a SIGKILL. A crash
    prints the Python traceback too.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``).
    name : str
        The logger name of the start-up lines.
    args : sequence of str, optional
        The command line given to ``rclpy.init`` (default ``sys.argv``).
    stop_requested : callable, optional
        ``stop_requested(node)`` True ends the spin as a stop signal does (the node is done).
    after_spin : callable, optional
        ``after_spin(executor, node)`` runs once the spin has ended (also when a stop came
        while the node was being built), before the bounded clean-up; its return is the exit
        code. A stop signal ends the spin and leaves the context valid (rclpy's own signal
        handlers are never installed), so the hook can still spin the executor (the
        recorder takes what is still queued, then finishes its file).

    """
    faulthandler.enable()
    try:
        return _run_node(factory, name, args, stop_requested, after_spin)
    finally:
        cancel_teardown_bound()


def _run_node(factory: Callable[[], Node], name: str, args: Optional[Sequence[str]],
              stop_requested: Optional[Callable[[Node], bool]],
              after_spin: Optional[Callable[[SingleThreadedExecutor, Node], int]]) -> int:
    # The Python handler alone sees SIGINT / SIGTERM: it records the request (one arriving
    # while the node is being built is not lost) and the spin looks for it at least every
    # STOP_POLL_S; it must not raise KeyboardInterrupt at a random point (inside a message
    # conversion that surfaces as a RuntimeError and exit code 1). rclpy's own handlers are
    # not installed: their C++ thread, woken by the signal, walks rclpy's list of signal guard
    # conditions while the teardown here unregisters the executor's and frees the list
    # (rclpy signal_handler.cpp, no lock): under load the simulator died of SIGSEGV in
    # executor.shutdown, 1 stop in 3 of test_foxglove_server's stalled-client graph beside 4
    # CPU-bound processes (bench/bench_teardown.py --rclpy-handlers).
    _STOP.clear()
    for stop_signal in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop_signal, _ignore_signal)
    logger = rclpy.logging.get_logger(name)
    try:
        _init_quietly(args)
    except RCLError as error:
        if _STOP:
            return 0
        logger.fatal(f'cannot start: {one_line(error)}')
        return EXIT_STARTUP_ERROR
    node = None
    if not _STOP:
        try:
            node = factory()
        except STARTUP_ERRORS as error:
            if not _STOP:      # else: the context was shut down under the node being built
                logger.fatal(f'cannot start: {one_line(error)}')
                rclpy.try_shutdown()
                return EXIT_STARTUP_ERROR
        except BaseException:
            # an unexpected failure while building: the exit it leads to is bounded too (a
            # worker pool the half-built node started would otherwise hold the exit)
            bound_teardown()
            raise
    if _STOP:
        logger.info('stopped during start-up')
    if _STOP and (node is None or after_spin is None):
        return _end_stopped_start(node)
    try:
        executor = _NodeExecutor()
        executor.add_node(node)
    except RCLError as error:
        # the context shut down since the check above ("the given context is not valid"), by
        # anything but our stop signal (rclpy's handlers are not installed): a stop too
        if rclpy.ok():
            bound_teardown()
            raise
        _free_half_built(error)
        logger.info('stopped during start-up')
        return _end_stopped_start(node)
    except BaseException:
        bound_teardown()
        raise
    code = 0
    try:
        try:
            _spin_until_stopped(executor, node, stop_requested)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RCLError:
            # a callback running while the context is shut down ("context is invalid")
            if rclpy.ok():
                raise
        finally:
            # a second Ctrl-C must not break the clean-up
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            try:
                if after_spin is not None:
                    code = after_spin(executor, node)
            finally:
                bound_teardown()
                executor.shutdown(timeout_sec=0.5)
                node.destroy_node()
                rclpy.try_shutdown()
    except KeyboardInterrupt:
        pass
    return code


class _NodeExecutor(SingleThreadedExecutor):
    """The nodes' executor; one whose ``__init__`` failed (the context shut down) dies quietly."""

    # rclpy's __del__ reads this attribute, which __init__ sets last: without the class
    # default, a failed __init__ printed "Exception ignored ... AttributeError" at collection
    _sigint_gc = None


def _free_half_built(error: BaseException) -> None:
    """
    Free, quietly, what an executor's failed ``__init__`` left behind.

    Its frames (held by ``error``'s traceback) hold the half-built executor and guard
    conditions, whose rclpy ``__del__`` raise AttributeError (printed as "Exception ignored
    ... Traceback"): the traceback is dropped and they are collected here, those errors not
    shown; any other stays shown.
    """
    previous = sys.unraisablehook

    def hook(unraisable) -> None:
        if not isinstance(unraisable.exc_value, AttributeError):
            previous(unraisable)

    sys.unraisablehook = hook
    try:
        error.__traceback__ = None
        gc.collect()
    finally:
        sys.unraisablehook = previous


def _end_stopped_start(node: Optional[Node]) -> int:
    """End a node stopped before its spin began: the bounded clean-up, then exit code 0."""
    bound_teardown()
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()
    return 0


TEARDOWN_LIMIT_S = 8.0  # before ros2 launch's SIGKILL (SIGTERM at 5 s, SIGKILL at 10 s) [s]


def bound_teardown() -> None:
    """From now on: alive TEARDOWN_LIMIT_S later, the process dumps its threads and exits 1."""
    # faulthandler's watchdog is a C thread: it fires even while a stuck rcl call holds the GIL
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True)


def cancel_teardown_bound() -> None:
    """Say the clean-up is over (the caller may go on in this process): no exit after all."""
    faulthandler.cancel_dump_traceback_later()


# faulthandler's line as bound_teardown's limit passes, then its dump of a thread whose last
# frame is rcl's teardown called by rclpy
_TEARDOWN_TIMEOUT = re.compile(r'^Timeout \(\d+:\d\d:\d\d(?:\.\d+)?\)!$', re.MULTILINE)
_STUCK_IN_RCL = re.compile(
    r'^Thread 0x[0-9a-f]+ \(most recent call first\):\n'
    r'  File "[^"]*/rclpy/(?:node|context|__init__)\.py", line \d+ in '
    r'(?:destroy_node|try_shutdown|shutdown|_shutdown)$', re.MULTILINE)


def stuck_in_rcl_teardown(returncode: int, output: str) -> bool:
    """
    Whether a node's exit is the bounded clean-up's, its main thread stuck in rcl's teardown.

    ``output`` is the node's stderr (its end suffices). Fast DDS 2.14.5, the newest the Jazzy
    wheels have, can deadlock deleting the process's participant (``destroy_node`` of its
    last node: ``DomainParticipant::set_listener`` waits for a discovery callback that waits
    for it); ``bench/bench_teardown.py`` counts about 1 teardown in 100 on a loaded machine,
    whatever the order the processes stop in. The node's own work had ended; what is lost is
    its participant's goodbye (its peers drop it at the lease's end).
    """
    return (returncode == 1 and bool(_TEARDOWN_TIMEOUT.search(output))
            and bool(_STUCK_IN_RCL.search(output)))


STOP_POLL_S = 0.1  # the spin looks for a stop request at least this often [s]


def _spin_until_stopped(executor: SingleThreadedExecutor, node: Node,
                        stop_requested: Optional[Callable[[Node], bool]] = None) -> None:
    """
    Spin until a stop signal or a shutdown of the context, whichever is seen first.

    ``executor.spin()`` waits for as long as nothing is ready, and the wake-up rclpy gives a
    signal can be missed: under load, about 1 stop in 40 left the simulator in ``rcl_wait``
    for good, on simulated time, where no timer fires once the /clock publisher has stopped
    with the same Ctrl-C. Waits of at most STOP_POLL_S, and the request recorded by the
    Python handler (it runs between two waits), end the spin either way.

    """
    while not _STOP and executor.context.ok() and not (
            stop_requested is not None and stop_requested(node)):
        executor.spin_once(timeout_sec=STOP_POLL_S)


def _init_quietly(args: Optional[Sequence[str]]) -> None:
    """
    ``rclpy.init`` with no signal handlers, without rcl's own ERROR line when it fails.

    Ours says why, once. The ``rcl`` logger is raised to FATAL for the call and put back
    after, unless the command line sets log levels itself (``--log-level``), which then
    stand. rclpy installs no signal handler: only the Python handler sees a stop signal.

    """
    argv = list(sys.argv if args is None else args)
    quiet = '--log-level' not in argv
    previous = rclpy.logging.get_logger_effective_level('rcl')
    if quiet:
        rclpy.logging.set_logger_level('rcl', rclpy.logging.LoggingSeverity.FATAL)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    finally:
        if quiet:
            rclpy.logging.set_logger_level('rcl', previous)


_STOP: set[int] = set()


def _ignore_signal(signum, frame) -> None:
    """Python-level SIGINT / SIGTERM handler of the nodes: the spin sees the request."""
    _STOP.add(signum)


TAKE_BATCH = 200  # queued messages taken in one callback, at most


class BatchTakeUnavailable(RuntimeError):
    """This rclpy has no ``handle.take_message``: the executor alone delivers."""


def take_queued(subscription: Any, limit: int = TAKE_BATCH) -> Iterator[tuple]:
    """
    Take the messages already queued on ``subscription`` (at most ``limit``), as (msg, info).

    The executor waits once per message it hands over, which costs several times what a
    callback does with one; taking what is already queued (as the executor itself does) keeps
    a node ahead of fast streams. Ends at an empty queue or a destroyed subscription; raises
    :class:`BatchTakeUnavailable` when the handle API is not there (another rclpy).

    """
    for _ in range(limit):
        try:
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type,
                                                         subscription.raw)
        except InvalidHandle:
            return
        except (AttributeError, TypeError) as err:
            raise BatchTakeUnavailable(str(err)) from None
        if taken is None:
            return
        yield taken


def one_line(error: BaseException | str, limit: int = MESSAGE_CHARS) -> str:
    """
    Format an error as one line of at most ``limit`` characters.

    Lines are joined, rclpy's caret lines under a name are dropped and rcl's source locations
    (``, at /project/src/parser.c:271``) removed.

    """
    text = str(error)
    lines = [line.strip() for line in text.splitlines()]
    text = ' '.join(line for line in lines if line and set(line) != {'^'})
    text = re.sub(r',? at /\S+\.(?:c|cpp|h|hpp):\d+', '', text)
    if not text:
        text = type(error).__name__ if isinstance(error, BaseException) else 'unknown error'
    return text if len(text) <= limit else text[:limit] + '...'


def exit_with(code: int) -> None:
    """Exit the process with ``code`` (console scripts)."""
    sys.exit(code)
