"""
Parameter declaration with descriptors, and what every node's ``main`` shares.

Every parameter carries a description ending in its unit, a range where it has one and
``read_only`` for structural settings; live ones are validated by the node's on-set callback.
"""

from __future__ import annotations

from pathlib import Path
import signal
import sys
from typing import Any, Callable, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

PACKAGE = 'ved_bridge_sim'
STARTUP_ERRORS = (ValueError, ParameterException, InvalidParameterValueException,
                  InvalidParameterTypeException)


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
    An array parameter whose default is the empty array of type ``kind``.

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
    """A successful on-set result."""
    return SetParametersResult(successful=True, reason=reason)


def reject(reason: str) -> SetParametersResult:
    """A rejected on-set result carrying its reason."""
    return SetParametersResult(successful=False, reason=reason)


def config_dir() -> Path:
    """
    The package's config directory: the installed share directory, else the source tree's.

    The editable install of the venv installs no data files, so the repository's ``config/``
    (next to the package) is the fallback.

    """
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config'
        if share.is_dir():
            return share
    except (ImportError, LookupError, OSError, ValueError):
        pass
    return Path(__file__).resolve().parents[2] / 'config'


def resolve_config_file(name_or_path: str) -> Path:
    """An existing file: the path itself, else a file of that name in :func:`config_dir`."""
    path = Path(name_or_path).expanduser()
    if path.is_file():
        return path
    candidate = config_dir() / name_or_path
    if not path.is_absolute() and candidate.is_file():
        return candidate
    raise ValueError(f'file {name_or_path!r} not found (nor in {str(config_dir())!r})')


def run_node(factory: Callable[[], Node], name: str,
             args: Optional[Sequence[str]] = None) -> int:
    """
    The ``main`` of every node: init, build, spin, clean exit on Ctrl-C or SIGTERM.

    A node that cannot start (a bad parameter, a bad file) logs one clear line and exits 1.

    """
    # rclpy's handler (installed by init) shuts the context down on SIGINT / SIGTERM and
    # then calls the Python handler: that one must not raise KeyboardInterrupt at a random
    # point (inside a message conversion it surfaces as a RuntimeError and exit code 1).
    for stop_signal in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop_signal, _ignore_signal)
    rclpy.init(args=args)
    try:
        node = factory()
    except STARTUP_ERRORS as error:
        rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RCLError:
            # a callback running while SIGINT shuts the context down ("context is invalid")
            if rclpy.ok():
                raise
        finally:
            # a second Ctrl-C (or rclpy's chained handler) must not break the clean-up
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            executor.shutdown(timeout_sec=0.5)
            node.destroy_node()
            rclpy.try_shutdown()
    except KeyboardInterrupt:
        pass
    return 0


def _ignore_signal(signum, frame) -> None:
    """Python-level SIGINT / SIGTERM handler of the nodes: rclpy does the shutdown."""


def exit_with(code: int) -> None:
    """Exit the process with ``code`` (console scripts)."""
    sys.exit(code)
