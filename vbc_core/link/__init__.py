"""The link layer: authenticated sessions, acknowledgements and retransmission (docs/link.md).

Pure "sans-I/O" state machines like the grammar engine: :class:`LinkSender` and
:class:`LinkReceiver` take events and return events; keys and counter state come in as
values and go out as :class:`StateChanged` events; files live at the CLI edge
(``vbc_core.link_files``). Modalities know nothing of it: a frame is just more LVU symbols.
"""

from .exchange import ChannelModel, ExchangeResult, ModelChannel, Timing, exchange
from .frame import (
    ACK,
    NACK,
    LinkError,
    LinkKey,
    SessionCollector,
    answer_frame,
    link_spec,
    session_frame,
    session_tag,
)
from .receiver import Accepted, Answer, LinkReceiver, ReceiverState, StateChanged
from .sender import Delivered, Ignored, LinkSender, NotDelivered, SenderPhase, Transmit
from .split import SplitReceiver

__all__ = [
    "ACK", "NACK", "Accepted", "Answer", "ChannelModel", "Delivered", "ExchangeResult",
    "Ignored", "LinkError", "LinkKey", "LinkReceiver", "LinkSender", "ModelChannel",
    "NotDelivered", "ReceiverState", "SenderPhase", "SessionCollector", "SplitReceiver",
    "StateChanged", "Timing", "Transmit", "answer_frame", "exchange", "link_spec",
    "session_frame", "session_tag",
]
