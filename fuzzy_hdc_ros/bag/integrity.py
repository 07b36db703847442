"""What a reader checked of a bag, what it could not check and what it found damaged: the
report no library's reader gives."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from enum import StrEnum

from fuzzy_hdc_ros.bag.errors import BagDamageWarning


class Check(StrEnum):
    """The state of one CRC (the summary's or the data section's)."""

    OK = "ok"
    ABSENT = "absent"  #: the writer stored none (0)
    NOT_READ = "not read"  #: the tool did not read what it covers
    MISMATCH = "mismatch"


@dataclass
class Integrity:
    """Checks done so far by one :class:`~.reader.BagReader`.

    ``summary``: the summary CRC (:attr:`Check.NOT_READ` when the file has no summary).
    ``data_section``: the data-section CRC, checked only by a pass that reads the whole data
    section in file order (a scan, :meth:`~.reader.BagReader.verify`, the chunk iteration
    of ``plot``/``play`` when it runs to the end). ``chunks_checked`` chunks matched their
    CRC, ``chunks_without_crc`` had none, ``chunks_damaged`` failed. ``damage``: one line per
    problem found (the damaged part was skipped, or read another way).
    """

    summary: Check = Check.NOT_READ
    data_section: Check = Check.NOT_READ
    chunks_checked: int = 0
    chunks_without_crc: int = 0
    chunks_damaged: int = 0
    chunks_total: int = 0
    damage: list[str] = field(default_factory=list)
    #: put before every warning (the file name)
    source: str = field(default="", repr=False)
    _seen: set[int] = field(default_factory=set, repr=False)

    @property
    def ok(self) -> bool:
        """No damage found (which is not the same as everything checked)."""
        return not self.damage

    def report(self, text: str) -> None:
        """Record one problem and warn about it (:class:`BagDamageWarning`)."""
        text = f"{self.source}: {text}" if self.source else text
        self.damage.append(text)
        warnings.warn(text, BagDamageWarning, stacklevel=3)

    def chunk_ok(self, offset: int, has_crc: bool) -> None:
        """Book the chunk at ``offset``: its records passed (once per chunk)."""
        if offset not in self._seen:
            self._seen.add(offset)
            if has_crc:
                self.chunks_checked += 1
            else:
                self.chunks_without_crc += 1

    def chunk_damaged(self, offset: int, reason: object) -> None:
        """Report the chunk at ``offset`` as unusable (once per chunk)."""
        if offset not in self._seen:
            self._seen.add(offset)
            self.chunks_damaged += 1
            self.report(f"chunk at offset {offset}: {reason}; its messages are skipped")

    def unchecked(self) -> list[str]:
        """What could not be verified, as short phrases (empty when everything was)."""
        out = []
        if self.summary is Check.ABSENT:
            out.append("summary CRC (none in this file)")
        if self.data_section is Check.ABSENT:
            out.append("data-section CRC (none in this file)")
        elif self.data_section is Check.NOT_READ:
            out.append("data-section CRC (not all of the data section read)")
        read = self.chunks_checked + self.chunks_without_crc + self.chunks_damaged
        if self.chunks_total > read:
            out.append(f"{self.chunks_total - read} of {self.chunks_total} chunk CRCs (not read)")
        if self.chunks_without_crc:
            out.append(f"{self.chunks_without_crc} chunks have no CRC")
        return out

    def describe(self) -> str:
        """One line: what was checked and what was not."""
        done = [f"summary CRC {self.summary.value}", f"data-section CRC {self.data_section.value}"]
        done.append(f"{self.chunks_checked} of {self.chunks_total} chunk CRCs ok")
        text = ", ".join(done)
        if self.chunks_damaged:
            text += f", {self.chunks_damaged} damaged"
        if self.damage:
            text += f"; {len(self.damage)} problems found"
        return text
