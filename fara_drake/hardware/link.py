"""The LCM link between a controller and an arm: URL, channels, messages, their checks.

The messages are those of Drake's arm drivers (messages.py): `lcmt_iiwa_status` /
`lcmt_iiwa_command` (the default) or `lcmt_panda_status` / `lcmt_panda_command`, which
carry any number of joints. The command is torque only, as Drake's `IiwaCommandSender` in
`IiwaControlMode.kTorqueOnly` (or `PandaCommandSender` in `PandaControlMode.kTorque`)
writes it.

Time stamps (`utime`, microseconds) are the arm's clock:
- a status carries the time t_k at which the arm measured it;
- a command carries the time at which the arm is to apply it. `serve` answers the status
  of t_k with the command for t_k+1 = t_k + T: the arm applies it over [t_k+1, t_k+2) if
  it arrives before the arm's driver latches its command at t_k+1 (otherwise the driver
  holds the previous one: a deadline miss).

Drake's `DrakeLcm` does not refuse a bad URL (the LCM library prints a line and the
object receives nothing), so the URL is checked here first.
"""

from __future__ import annotations

import ipaddress
import re
import time
from dataclasses import dataclass
from urllib.parse import parse_qsl, urlsplit

from ..errors import InputError
from .messages import MESSAGES, MessageSet

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
STATUS_CHANNEL = MESSAGES["iiwa"].status_channel  # the default messages' channels
COMMAND_CHANNEL = MESSAGES["iiwa"].command_channel
MAX_CHANNEL = 63  # LCM_MAX_CHANNEL_NAME_LENGTH
_CHANNEL = re.compile(r"^[A-Za-z0-9_.\-/]+$")
_UDPM_OPTIONS = {"ttl": (0, 255), "recv_buf_size": (1, 2**31 - 1)}


class LinkError(InputError):
    """A bad URL or channel, or a message that does not fit the arm: exit 2."""


@dataclass(frozen=True)
class LinkSpec:
    """Where the two sides meet: an LCM URL (`udpm://GROUP:PORT?ttl=0` for multicast on
    this machine, `memq://` inside one process), the two channel names (None: the message
    set's, IIWA_STATUS / IIWA_COMMAND or PANDA_STATUS / PANDA_COMMAND) and the message set
    ("iiwa" or "panda", messages.py)."""

    url: str = DEFAULT_URL
    status_channel: str | None = None
    command_channel: str | None = None
    messages: str = "iiwa"

    def __post_init__(self):
        if self.messages not in MESSAGES:
            raise LinkError(
                f"--messages {self.messages!r}: must be one of {', '.join(MESSAGES)} "
                f"(Drake's lcmt_iiwa_* or lcmt_panda_* driver messages)"
            )
        for name in ("status_channel", "command_channel"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, getattr(self.message_set, name))
        check_url(self.url)
        for name in ("status_channel", "command_channel"):
            check_channel(name.replace("_", "-"), getattr(self, name))
        if self.status_channel == self.command_channel:
            raise LinkError(
                f"--command-channel {self.command_channel!r}: must differ from "
                f"--status-channel (both sides would read their own messages)"
            )

    @property
    def message_set(self) -> MessageSet:
        return MESSAGES[self.messages]


def check_url(url: str) -> None:
    """`udpm://GROUP:PORT[?ttl=N&recv_buf_size=N]` (GROUP a multicast address, PORT 1-65535)
    or `memq://`; raises LinkError naming what is wrong."""
    show = f"--lcm {url!r}"
    if not isinstance(url, str) or "://" not in url:
        raise LinkError(f"{show}: expected udpm://GROUP:PORT?ttl=0 or memq://")
    parts = urlsplit(url)
    if parts.scheme == "memq":
        if parts.netloc or parts.path or parts.query:
            raise LinkError(f"{show}: memq:// takes no address")
        return
    if parts.scheme != "udpm":
        raise LinkError(f"{show}: the provider {parts.scheme!r} is not supported (udpm or memq)")
    try:
        group, port = parts.hostname, parts.port
    except ValueError:
        raise LinkError(f"{show}: the port must be a whole number from 1 to 65535") from None
    if group is None or port is None or not 1 <= port <= 65535:
        raise LinkError(f"{show}: expected udpm://GROUP:PORT with PORT from 1 to 65535")
    try:
        multicast = ipaddress.IPv4Address(group).is_multicast
    except ValueError:
        multicast = False
    if not multicast:
        raise LinkError(
            f"{show}: {group!r} is not an IPv4 multicast group (224.0.0.0 to 239.255.255.255)"
        )
    _check_options(show, parts.query)


def _check_options(show: str, query: str) -> None:
    for key, value in parse_qsl(query, keep_blank_values=True, strict_parsing=False):
        if key not in _UDPM_OPTIONS:
            raise LinkError(f"{show}: unknown option {key!r} (known: {', '.join(_UDPM_OPTIONS)})")
        low, high = _UDPM_OPTIONS[key]
        if not value.isdigit() or not low <= int(value) <= high:
            raise LinkError(
                f"{show}: option {key} = {value!r} must be a whole number from {low} to {high}"
            )


def check_channel(flag: str, channel: str) -> None:
    if (
        not isinstance(channel, str)
        or not 1 <= len(channel) <= MAX_CHANNEL
        or not _CHANNEL.match(channel)
    ):
        raise LinkError(
            f"--{flag} {channel!r}: a channel name is 1 to {MAX_CHANNEL} letters, "
            f"digits or _ . - /"
        )


RECEIVE_BUFFER = 4 * 2**20  # bytes


def lcm_url(url: str) -> str:
    """The URL a DrakeLcm opens: a udpm URL without `recv_buf_size` asks for a receive
    buffer of RECEIVE_BUFFER bytes. At 1 kHz a process descheduled for 50 ms on a loaded
    machine comes back to 50 statuses; with the system's default buffer (208 KiB here)
    one in ten statuses was lost at a load average of 14 on 2 cores, with 4 MiB one in 150
    (docs/hardware.md)."""
    if not url.startswith("udpm://") or "recv_buf_size=" in url:
        return url
    return f"{url}{'&' if '?' in url else '?'}recv_buf_size={RECEIVE_BUFFER}"


def open_lcm(spec: LinkSpec):
    """A DrakeLcm on the checked URL (with `lcm_url`'s receive buffer)."""
    from pydrake.lcm import DrakeLcm

    return DrakeLcm(lcm_url(spec.url))


def joint_count_error(kind: str, channel: str, found: int, expected: int):
    """A LinkError when a message's joint count is not the arm's, else None."""
    if found == expected:
        return None
    return LinkError(
        f"{kind} on {channel}: the message has {found} joints; the scenario's arm has {expected}"
    )


def stamp(t: float) -> int:
    """Seconds as a message's utime (whole microseconds)."""
    return int(round(t * 1e6))


def sample_index(utime: int, period: float) -> int:
    """The control sample k a message's utime stands for: round(utime / (T 1e6)).

    A stamp is not the sample's time to the last bit. Drake's driver systems
    (`IiwaStatusSender`, `IiwaCommandSender`) truncate t * 1e6 to whole microseconds, and
    where k T falls just below a whole number of microseconds in floating point (t = 1.025 s
    is 1.0249999999999999) the stamp is 1 us early: 24 of the 3001 statuses of a 3 s
    session at 1 kHz. A loop that took utime * 1e-6 for the sample's time then ran its
    controller to 1 us short of the next sample, so that sample's update was late
    (docs/hardware.md, "Stamps"). Every consumer of a stamp goes through this function and
    uses k T."""
    return round(utime * 1e-6 / period)


class MessageHandler:
    """An LCM handler of one channel: decodes each message of `message_type`, keeps the
    first one whose joint count (field `joints`) is not the arm's in `bad`, and passes
    the others to `accept(wall, message)` with their arrival time (time.monotonic, the
    same clock in every process of a machine). A message that does not decode as
    `message_type` (the other side speaks the other message set) is refused too."""

    kind = "a message"

    def __init__(self, message_type, joints: str, n: int, channel: str):
        self._decode, self._joints = message_type.decode, joints
        self._type_name = message_type.__name__
        self.n, self.channel = n, channel
        self.bad: LinkError | None = None

    def __call__(self, data: bytes) -> None:
        wall = time.monotonic()
        try:
            message = self._decode(data)
        except ValueError:
            self.bad = self.bad or LinkError(
                f"{self.kind} on {self.channel}: not a {self._type_name} message (are both "
                f"sides started with the same --messages?)"
            )
            return
        wrong = joint_count_error(self.kind, self.channel, getattr(message, self._joints), self.n)
        if wrong is not None:
            self.bad = self.bad or wrong
            return
        self.accept(wall, message)

    def accept(self, wall: float, message) -> None:
        raise NotImplementedError
