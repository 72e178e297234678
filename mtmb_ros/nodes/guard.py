"""The last-resort handler of every callback of the project's nodes: an exception is logged, never fatal.

rclpy's executors let an exception of a callback escape ``spin_once`` and end the process (``[FATAL]
Exception in 'services' callback``), with no answer to the client. The validation of each request comes
first and names the problem; these wrappers catch what it missed: a service still answers (``success:
false`` and the error, when the response has those fields) and a timer or subscription callback returns.
"""

import functools
import traceback
from typing import Any, Callable, Optional, TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from rclpy.node import Node

Request = TypeVar('Request')
Response = TypeVar('Response')
T = TypeVar('T')


def _log(node: 'Node', what: Optional[str], exc: BaseException) -> None:
    node.get_logger().error(f'{what}: unexpected {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}')


def service(node: 'Node', callback: Callable[[Request, Response], Response],
            what: Optional[str] = None) -> Callable[[Request, Response], Response]:
    """Return ``callback(request, response)`` that always answers."""
    what = what or getattr(callback, '__name__', 'service')

    @functools.wraps(callback)
    def guarded(request: Request, response: Response) -> Response:
        try:
            return callback(request, response)
        except Exception as e:     # the last resort: answer instead of dying
            _log(node, what, e)
            if hasattr(response, 'success'):
                response.success = False
            if hasattr(response, 'message'):
                response.message = f'internal error in {what} ({type(e).__name__}: {str(e)[:200]}); the node is up'
            return response
    return guarded


def callback(node: 'Node', fn: Callable[..., T], what: Optional[str] = None) -> Callable[..., Optional[T]]:
    """Return ``fn(*args)`` that logs an exception instead of raising it (timers, subscriptions, futures)."""
    what = what or getattr(fn, '__name__', 'callback')

    @functools.wraps(fn)
    def guarded(*args: Any) -> Optional[T]:
        try:
            return fn(*args)
        except Exception as e:     # the last resort
            _log(node, what, e)
            return None
    return guarded
