"""The stream contract: how a batched array stream carries exact sample times and its own description.

An array stream (``accel``, ``truth``) is a series of ``std_msgs/msg/Float64MultiArray`` batches in the
``[samples, channels]`` layout of :mod:`pg_sim_ros.io.bags`. A stream is cut into *segments*: one per run of a
publisher (a simulator node's lifetime, a recording, one pass of a replay). Under contract version
:data:`CONTRACT_VERSION` (2):

- sample ``k`` of a segment (k >= 0, counted from the segment start) holds ``t_k = k / fs`` in column 0: the
  time since the segment start (s, float64, exact to about 1e-10 s after 10 days of streaming, where epoch
  seconds resolve only 0.24 us, 0.3 % of a 12.8 kHz sample period);
- the segment start ``start_ns`` is an integer: ns since the Unix epoch on the publisher's clock (0 for an offline
  simulation, whose clock is the simulation time); sample ``k`` happened at :func:`sample_time_ns`
  ``start_ns + round(k 1e9 / fs)``, exactly in integer arithmetic, which is also the header stamp of the batch's
  ``sensor_msgs/msg/JointState`` and a batch's bag log time (its first sample's);
- the sample rate fs (Hz), the column names and units, the batch size, the segment id and the contract version
  are declared in a :class:`StreamInfo`, never estimated from the time column;
- consumers check continuity by sample count (:class:`pg_analysis.readers.SampleCounter`): ``k = round(t fs)``
  must advance by exactly one per sample, within a batch and from one batch to the next (a jump forward is a gap
  of that many samples, a step back an overlap).

Live, the description is :meth:`StreamInfo.to_json` in a ``std_msgs/msg/String`` on the latched topic
``<base>/stream_info`` (reliable, transient local, depth 1; the simulator's ``~/stream_info``), republished at every
new segment. It describes the array streams ``<base>/<role>`` for each role of ``streams`` (``accel``,
``truth``): :func:`info_topic` and :func:`stream_topic` turn one name into the other. JSON of version 2::

    {"contract": 2, "segment": "/pg_sim@1790000000123456789", "start_ns": 1790000000123456789,
     "source": "/pg_sim",
     "streams": {"accel": {"sample_rate": 12800.0, "batch_size": 1280,
                           "columns": ["time", "planet1_radial", ...], "units": ["s", "m/s^2", ...]}}}

In a bag the same fields are stored per topic in the custom data ``pg_sim_ros.streams``
(:class:`pg_sim_ros.io.bags.StreamSpec`).

Version 1 is every stream written before the contract (bags without a ``contract`` entry): column 0 holds
seconds on the publisher's clock (epoch seconds for live recordings, the simulation time for ``pgsim simulate``),
i.e. a segment starting at 0 ns; the rate is the declared one where a description exists, and continuity is
checked step by step (:func:`pg_analysis.readers.check_time_column`), which also suits rig logs whose clocks
jitter or drift. A replay of such a bag declares it as version 1.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["CONTRACT_VERSION", "INFO_ROLE", "LEGACY_CONTRACT", "StreamInfo", "StreamLayout", "check_layout",
           "info_topic", "sample_time_ns", "segment_id", "stream_topic"]

#: Version of the stream contract this package writes.
CONTRACT_VERSION = 2
#: Version of streams written before the contract (column 0 = seconds on the publisher's clock).
LEGACY_CONTRACT = 1
#: Last name of the stream-description topic beside the streams it describes.
INFO_ROLE = "stream_info"
_NS_PER_S = 1_000_000_000


def check_layout(name: str, columns: Sequence[str], units: Sequence[str], sample_rate: float) -> None:
    """Check the layout of an array stream: column 0 ``time`` in ``s``, one unit per column, a finite rate > 0.

    Raises
    ------
    ValueError
        Naming the stream ``name``, the values and the rule.
    """
    rate_ok = not isinstance(sample_rate, bool) and isinstance(sample_rate, (int, float)) and math.isfinite(
        sample_rate) and sample_rate > 0
    if (list(columns[:1]) != ["time"] or list(units[:1]) != ["s"] or len(columns) != len(units) or not rate_ok
            or not all(isinstance(c, str) for c in (*columns, *units))):
        raise ValueError(f"{name}: column 0 must be 'time' in 's' and the sample rate finite and > 0, with one unit "
                         f"(str) per column; got columns {list(columns)} in {list(units)} at {sample_rate!r} Hz")


@dataclass(frozen=True)
class StreamLayout:
    """The declared layout of one array stream of a segment.

    Parameters
    ----------
    sample_rate : float
        Sample rate fs (Hz), finite and > 0.
    columns, units : tuple of str
        Column names and units; column 0 is ``time`` in ``s``.
    batch_size : int
        Samples per message (0: not fixed, e.g. a rig log imported in blocks).
    """

    sample_rate: float
    columns: tuple[str, ...]
    units: tuple[str, ...]
    batch_size: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "units", tuple(self.units))
        check_layout("stream", self.columns, self.units, self.sample_rate)
        object.__setattr__(self, "sample_rate", float(self.sample_rate))
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int) or self.batch_size < 0:
            raise ValueError(f"batch_size = {self.batch_size!r} must be an int >= 0 (0 = not fixed)")

    @property
    def batch_period(self) -> float:
        """Stream time of one batch (s); 0 when the batch size is not fixed."""
        return self.batch_size / self.sample_rate


@dataclass(frozen=True)
class StreamInfo:
    """Description of one segment of a publisher's array streams (the JSON of ``<base>/stream_info``).

    Parameters
    ----------
    segment : str
        Segment id, unique per segment of a publisher (:func:`segment_id`).
    start_ns : int
        Segment start (ns since the Unix epoch on the publisher's clock; 0 for simulation time), >= 0.
    streams : mapping of str to StreamLayout
        The array streams by role (the last name of their topic: ``accel``, ``truth``).
    source : str
        Who publishes the segment (a node's full name, a bag).
    contract : int
        Contract version: :data:`CONTRACT_VERSION`, or :data:`LEGACY_CONTRACT` for a replayed old bag.

    Examples
    --------
    >>> info = StreamInfo("/pg_sim@5", 5, {"accel": StreamLayout(12800.0, ("time", "a"), ("s", "m/s^2"), 1280)})
    >>> StreamInfo.from_json(info.to_json()) == info
    True
    >>> info.time_ns(12800), info.time_ns(1)  # one second, and one sample (78125 ns) after the start
    (1000000005, 78130)
    """

    segment: str
    start_ns: int
    streams: Mapping[str, StreamLayout]
    source: str = ""
    contract: int = CONTRACT_VERSION

    def __post_init__(self) -> None:
        if not isinstance(self.segment, str) or not self.segment:
            raise ValueError(f"segment = {self.segment!r} must be a non-empty string")
        if isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int) or self.start_ns < 0:
            raise ValueError(f"start_ns = {self.start_ns!r} must be an integer >= 0 (ns since the epoch)")
        if self.contract not in (LEGACY_CONTRACT, CONTRACT_VERSION):
            raise ValueError(f"contract = {self.contract!r}: this package reads versions {LEGACY_CONTRACT} and "
                             f"{CONTRACT_VERSION}; update pg_sim_ros to read a newer stream")
        if not self.streams or not all(isinstance(r, str) and r and "/" not in r for r in self.streams):
            raise ValueError(f"streams {list(self.streams)} must name at least one role, each a topic's last name")
        object.__setattr__(self, "streams", dict(self.streams))

    @property
    def exact(self) -> bool:
        """Whether column 0 is ``k / fs`` since the start (version 2), so continuity is checked by sample count."""
        return self.contract >= CONTRACT_VERSION

    def time_ns(self, k: int, role: str | None = None) -> int:
        """Time (ns since the epoch) of sample ``k`` of the stream ``role`` (default: the first stream)."""
        layout = self.streams[role] if role is not None else next(iter(self.streams.values()))
        return sample_time_ns(self.start_ns, k, layout.sample_rate)

    def to_json(self) -> str:
        """The JSON text of this description (see the module docstring)."""
        return json.dumps({
            "contract": self.contract, "segment": self.segment, "start_ns": self.start_ns, "source": self.source,
            "streams": {role: {"sample_rate": s.sample_rate, "batch_size": s.batch_size, "columns": list(s.columns),
                               "units": list(s.units)} for role, s in self.streams.items()}})

    @classmethod
    def from_json(cls, text: str) -> StreamInfo:
        """Parse and check a description.

        Raises
        ------
        ValueError
            One line naming the field and the rule: not JSON, a missing or mistyped field, a layout that breaks
            :func:`check_layout`, an unknown contract version.
        """
        try:
            document = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"stream_info is not JSON ({exc})") from None
        if not isinstance(document, dict):
            raise ValueError(f"stream_info must be a JSON object, got {type(document).__name__}")
        missing = [k for k in ("contract", "segment", "start_ns", "streams") if k not in document]
        if missing:
            raise ValueError(f"stream_info lacks {missing}; it has {sorted(document)}")
        streams = document["streams"]
        if not isinstance(streams, dict):
            raise ValueError(f"stream_info streams must be an object of roles, got {streams!r}")
        layouts = {}
        for role, entry in streams.items():
            if not isinstance(entry, dict):
                raise ValueError(f"stream_info streams.{role} must be an object, got {entry!r}")
            try:
                layouts[role] = StreamLayout(entry.get("sample_rate"), tuple(entry.get("columns", ())),
                                             tuple(entry.get("units", ())), entry.get("batch_size", 0))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"stream_info streams.{role}: {exc}") from None
        return cls(segment=document["segment"], start_ns=document["start_ns"], streams=layouts,
                   source=str(document.get("source", "")), contract=document["contract"])


def sample_time_ns(start_ns: int, k: int, fs: float) -> int:
    """``start_ns + round(k 1e9 / fs)`` in exact rational arithmetic (ns), for any k and any float fs.

    Floating point would lose about 1 us at k ~ 1e10 (10 days at 12.8 kHz); the rate's float value is exact as a
    fraction. Halves round to even.

    Examples
    --------
    >>> sample_time_ns(1_790_000_000_000_000_000, 11_059_200_000, 12800.0)  # 10 days and 0 ns after the start
    1790864000000000000
    """
    numerator, denominator = _rate_ratio(fs)   # fs = numerator / denominator exactly
    quotient, remainder = divmod(int(k) * _NS_PER_S * denominator, numerator)
    twice = 2 * remainder
    return start_ns + quotient + int(twice > numerator or (twice == numerator and quotient % 2 == 1))


@lru_cache(maxsize=64)
def _rate_ratio(fs: float) -> tuple[int, int]:
    """The exact fraction of a float rate (Hz), in lowest terms."""
    return float(fs).as_integer_ratio()


def segment_id(source: str, start_ns: int) -> str:
    """The id of the segment of ``source`` starting at ``start_ns``: ``"<source>@<start_ns>"``."""
    return f"{source}@{start_ns}"


def info_topic(stream: str) -> str:
    """The stream-description topic beside the array stream ``stream`` (``/a/pg_sim/accel`` -> ``/a/pg_sim/
    stream_info``)."""
    base, _, _ = stream.rpartition("/")
    return f"{base}/{INFO_ROLE}"


def stream_topic(info: str, role: str) -> str:
    """The array stream ``role`` described on the topic ``info`` (``/a/pg_sim/stream_info``, ``accel`` ->
    ``/a/pg_sim/accel``)."""
    base, _, _ = info.rpartition("/")
    return f"{base}/{role}"
