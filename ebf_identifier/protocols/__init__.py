"""The node graph's protocols, ROS-free: flow control, start gate, stall watch, join buffer.

Each is a small state machine that is told the time (``now``, integer ns, from the one clock
of the node that holds it) and what happened, and answers with a decision. The nodes wire them
to rclpy and nothing more, and unit tests drive them without DDS
(``tests/unit/test_protocols.py``).

- :class:`FlowSender`: the flow-controlled sender (plant simulator, replayer), composed of
  the next three: the start gate, the pacing (a schedule in ns, or the window), the stall watch.
- :class:`AckWindow`: fast mode's flow control.
- :class:`StartGate`: wait for subscribers, then a settle time, or time out.
- :class:`StallWatch`: acknowledgements that stop: resume once, trickle, give up.
- :class:`JoinBuffer`: samples held while a joining identifier waits to start.
"""

from ebf_identifier.protocols.flow import AckWindow
from ebf_identifier.protocols.gate import GO
from ebf_identifier.protocols.gate import StartGate
from ebf_identifier.protocols.gate import TIMEOUT
from ebf_identifier.protocols.gate import WAIT
from ebf_identifier.protocols.join import JoinBuffer
from ebf_identifier.protocols.sender import FlowSender
from ebf_identifier.protocols.stall import StallActions
from ebf_identifier.protocols.stall import StallWatch

__all__ = ['AckWindow', 'FlowSender', 'GO', 'JoinBuffer', 'StallActions', 'StallWatch',
           'StartGate', 'TIMEOUT', 'WAIT']
