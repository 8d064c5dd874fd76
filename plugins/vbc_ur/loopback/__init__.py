"""A loopback UR controller (RTDE, dashboard, script ports) for protocol-contract tests."""

from .controller import LoopbackController, LoopbackError, Ports
from .process import LoopbackProcess

__all__ = ["LoopbackController", "LoopbackError", "LoopbackProcess", "Ports"]
