"""A loopback UR controller (RTDE, dashboard, script ports) for protocol-contract tests."""

from .controller import LoopbackController, LoopbackError, Ports
from .process import LoopbackProcess, private_host

__all__ = ["LoopbackController", "LoopbackError", "LoopbackProcess", "Ports", "private_host"]
