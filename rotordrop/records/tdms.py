"""LabVIEW TDMS files opened as channels, with npTDMS: a channel is named
"group/channel"; its ``unit_string`` property is its unit and its waveform properties
``wf_increment`` / ``wf_start_offset`` (s) its own timing, used when the map names no time
channel."""
from __future__ import annotations

from pathlib import Path

from .channels import Channel, as_vector, matching_name, shown
from .drop_record import RecordError

KIND = "TDMS"


class TdmsChannels:
    """The channels of a TDMS file, read whole (TDMS files of a drop are small)."""
    kind = KIND

    def __init__(self, path: str | Path):
        from nptdms import TdmsFile   # imported on use: every rotordrop command imports the records package
        self.path = Path(path)
        try:
            tdms = TdmsFile.read(str(self.path))
        except FileNotFoundError:
            raise RecordError(f"{self.path}: data file not found") from None
        except (OSError, ValueError, KeyError) as err:   # npTDMS's ways of refusing a file
            raise RecordError(f"{self.path}: not a readable TDMS file ({' '.join(str(err).split())})") from None
        self._channels = {f"{group.name}/{channel.name}": channel
                          for group in tdms.groups() for channel in group.channels()}
        if not self._channels:   # npTDMS reads a file that is not TDMS as one without segments
            raise RecordError(f"{self.path}: no TDMS channels (not a TDMS file, or an empty one)")
        self.metadata = {}

    def names(self) -> list[str]:
        return list(self._channels)

    def channel(self, name: str) -> Channel:
        found = matching_name(self.names(), name)
        if found is None:
            raise RecordError(f"{self.path}: no TDMS channel {name!r} (channels, as group/channel: "
                              f"{shown(self.names())})")
        channel = self._channels[found]
        properties = channel.properties
        increment = properties.get("wf_increment")
        return Channel(found, as_vector(channel[:], str(self.path), found),
                       unit=properties.get("unit_string") or None,
                       start=float(properties.get("wf_start_offset", 0.0)) if increment else None,
                       increment=float(increment) if increment else None)
