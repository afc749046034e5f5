"""Live in the lab: score Lab Streaming Layer streams and publish confidence back on LSL.

- :func:`~robconf.live.inlets.open_inlets` resolves the LSL streams a task spec reads and maps
  their channels to signals (``stream/label``, as the XDF importer names them);
- :class:`~robconf.live.session.LiveSession` runs :class:`robconf.scoring.online.OnlineScorer` on the
  samples as they arrive and publishes one outlet sample per update step;
- :func:`~robconf.live.replay.replay` publishes a log's streams on LSL (a source without a
  robot);
- :func:`~robconf.live._lsl.write_loopback_config` writes a liblsl configuration that keeps
  everything on 127.0.0.1 (set ``LSLAPICFG`` to it before :mod:`pylsl` is imported).

Nothing here imports :mod:`pylsl` until a stream is opened.
"""

from ._lsl import LOOPBACK_CONFIG, write_loopback_config
from .inlets import Inlet, channel_signals, check_channels, open_inlets, parse_inputs, parse_maps, spec_streams
from .replay import replay
from .session import LIVE_CONSTRAINTS, LiveResult, LiveSession, outlet_channels

__all__ = ["LIVE_CONSTRAINTS", "LOOPBACK_CONFIG", "Inlet", "LiveResult", "LiveSession", "channel_signals",
           "check_channels", "open_inlets", "outlet_channels", "parse_inputs", "parse_maps", "replay",
           "spec_streams", "write_loopback_config"]
