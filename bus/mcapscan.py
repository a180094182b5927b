"""An MCAP file read record by record: whole, cut mid-write, or damaged in the middle.

::

    magic │ header │ metadata │ chunk │ index… │ chunk ✗ │ index… │ chunk │ index… │ metadata │ data end │ summary… │ footer │ magic
                                              └─── damage: dropped, named ───┘                              a kill cuts here: the tail

The file is walked by the MCAP framing (opcode byte, uint64 LE length); each
record is parsed by mcap's own record classes and each chunk is decompressed by
mcap and checked against its CRC (``breakup_chunk(validate_crc=True)``). A
record that fails (a chunk whose data does not match its CRC or does not
decompress, a header that does not parse, an unknown opcode) is *damage*: the
walk resynchronises on the next plausible record, searched byte by byte from
just after it, and goes on, so every intact chunk after a damaged one is kept.
Every record must parse to exactly its length (mcap's writer pads none: a
record that ends early has a damaged length or opcode). A plausible record is a
Chunk whose data passes its CRC, a Metadata record, a Data End, or a Footer
followed by the closing magic. When none follows, the
bytes left are the *tail*: what a kill cut (its last record runs past the end of
the file).
"""

from __future__ import annotations

import mmap
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import CRCValidationError, breakup_chunk
from mcap.writer import MCAP0_MAGIC

from ardoise.errors import ArdoiseError

MAX_UNCOMPRESSED = 1 << 30  # [bytes]: a chunk claiming more is damaged (ardoise writes chunks of at most a few MiB)
FRAMING = struct.Struct("<BQ")  # a record's opcode and length [bytes]
READERS = {
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.CHUNK: Chunk.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read,
    Opcode.DATA_END: DataEnd.read,
    Opcode.FOOTER: Footer.read,
    Opcode.HEADER: Header.read,
    Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.METADATA: Metadata.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.SCHEMA: Schema.read,
    Opcode.STATISTICS: Statistics.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read,
}  # Message.read also takes the length: see _record_at
RESYNC = (Opcode.CHUNK, Opcode.METADATA, Opcode.DATA_END, Opcode.FOOTER)

DataRecord = Header | Schema | Channel | Message | Metadata


class RecordingError(ArdoiseError):
    """A recording is missing, unreadable, or not an ardoise recording."""


def recording_path(path: str | Path) -> Path:
    """``path`` as a recording to read: an existing file, else :class:`RecordingError` naming it and what is there."""
    p = Path(path)
    if p.is_dir():
        raise RecordingError(f"{p}: is a directory (expected an .mcap file written by ardoise)")
    if not p.exists():
        raise RecordingError(f"{p}: no such recording (expected an .mcap file written by ardoise)")
    if not p.is_file():
        raise RecordingError(f"{p}: not a regular file (expected an .mcap file written by ardoise)")
    return p


@dataclass(frozen=True)
class Damage:
    """Bytes of the file that do not read as intact records, dropped: ``[start, end)``."""

    start: int  # [bytes] offset of the record that failed (its opcode)
    end: int  # [bytes] offset of the next intact record
    record: str  # what the record at ``start`` claims to be ("chunk", "metadata", "record" for an unknown opcode)
    reason: str  # what was wrong with it: what was expected, what was found
    at: int  # index in Scan.records where what it held would have been

    @property
    def size(self) -> int:
        return self.end - self.start

    def describe(self) -> str:
        return f"{self.record} at byte {self.start}: {self.reason} ({self.size} bytes dropped, up to byte {self.end})"


@dataclass
class Scan:
    """An MCAP file read record by record: the intact records, the damage skipped, the cut tail."""

    path: Path
    size: int  # [bytes] of the file
    end: int  # [bytes]: where the whole records end; the rest is the tail a kill cut
    closed: bool = False  # the records end with the footer and the closing magic
    records: list[DataRecord] = field(default_factory=list)  # in file order; a schema or channel once
    damage: list[Damage] = field(default_factory=list)  # in file order
    error: str = ""  # why the tail is not a record cut by a kill (an unknown opcode, nothing plausible after it)

    @property
    def complete(self) -> bool:
        """Closed and intact: an indexed reader opens it and reads every record."""
        return self.closed and not self.damage and not self.error

    @property
    def cut(self) -> int:
        """[bytes] of the tail that no whole record covers."""
        return self.size - self.end

    @property
    def discarded(self) -> int:
        """[bytes] dropped: the damaged records and the cut tail."""
        return self.cut + sum(d.size for d in self.damage)

    @property
    def kept(self) -> int:
        """[bytes] read as intact records."""
        return self.size - self.discarded


class _Bad(Exception):
    """The record at an offset does not read; ``framing``: its opcode or length cannot be trusted."""

    def __init__(self, record: str, reason: str, framing: bool, cut: bool = False) -> None:
        super().__init__(reason)
        self.record, self.reason, self.framing, self.cut = record, reason, framing, cut  # cut: it runs past the end of the file


def scan(path: str | Path) -> Scan:
    """The records of the MCAP file at ``path``, whole, cut mid-write or damaged, in file order.

    Raises :class:`RecordingError` for a missing file, a directory or a file without the MCAP magic.
    """
    p = recording_path(path)
    with open(p, "rb") as f:
        magic = f.read(len(MCAP0_MAGIC))
        if magic != MCAP0_MAGIC:
            raise RecordingError(f"{p}: not an MCAP file (expected the MCAP magic {MCAP0_MAGIC.hex(' ')}, got {magic[:8].hex(' ') or 'an empty file'})")
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            out = Scan(p, len(mm), len(MCAP0_MAGIC))
            _walk(mm, out)
    return out


def _walk(mm: mmap.mmap, out: Scan) -> None:
    pos, size, seen = len(MCAP0_MAGIC), len(mm), set()
    while pos < size:
        try:
            opcode, end, inner = _record_at(mm, pos)
        except _Bad as bad:
            nxt = _resync(mm, pos + 1)
            if nxt is None and bad.framing:
                if not bad.cut:
                    out.error = f"the tail from byte {pos} is not a record cut by a kill: {bad.reason}"
                break  # the tail
            end = nxt if nxt is not None else pos + 9 + FRAMING.unpack_from(mm, pos)[1]
            out.damage.append(Damage(pos, end, bad.record, bad.reason, len(out.records)))
            pos = end
            continue
        for r in inner:
            if isinstance(r, (Schema, Channel)):
                if (type(r), r.id) in seen:
                    continue  # repeated in the summary section, or in a later chunk
                seen.add((type(r), r.id))
            if isinstance(r, (Header, Schema, Channel, Message, Metadata)):
                out.records.append(r)
        pos = end
        if opcode == Opcode.FOOTER:
            out.closed = True  # _record_at checked the closing magic
            pos = size
    out.end = min(pos, size)


def _record_at(mm: mmap.mmap, pos: int, resync: bool = False) -> tuple[int, int, list[McapRecord]]:
    """The record at ``pos``: (opcode, end offset, the record parsed, or a chunk's records); a chunk's data is checked against its CRC.

    Raises :class:`_Bad` saying what was expected and what was found. ``resync``: a chunk
    must also have a CRC to be checked by (what a resynchronisation trusts).
    """
    size = len(mm)
    if pos + FRAMING.size > size:
        raise _Bad("record", f"expected its length, got the end of the file after {size - pos} bytes", True, cut=True)
    opcode, length = FRAMING.unpack_from(mm, pos)
    try:
        kind = Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        raise _Bad("record", f"expected an MCAP opcode, got {opcode:#04x}", True) from None
    end = pos + FRAMING.size + length
    if end > size:
        raise _Bad(kind, f"expected its length of {length} bytes to end by the end of the file, got {size - pos - FRAMING.size}", True, cut=True)
    stream = ReadDataStream(BytesIO(mm[pos + FRAMING.size : end]))
    try:
        rec: McapRecord = Message.read(stream, length) if opcode == Opcode.MESSAGE else READERS[Opcode(opcode)](stream)
    except Exception as exc:  # noqa: BLE001 - whatever the parse hits, the record is damaged
        raise _Bad(kind, f"expected its fields to fit its {length} bytes, got {type(exc).__name__}{f': {exc}' if str(exc) else ''}", False) from None
    if stream.count != length:  # mcap's writer pads no record: a field that ends early is a damaged one (a length, an opcode)
        raise _Bad(kind, f"expected fields of exactly its {length} bytes, got {stream.count}", False)
    if isinstance(rec, Footer) and mm[end : end + len(MCAP0_MAGIC)] != MCAP0_MAGIC:
        raise _Bad(kind, "expected the closing MCAP magic after it", True, cut=len(mm) - end < len(MCAP0_MAGIC))
    return opcode, end, _chunk_records(rec, kind, resync) if isinstance(rec, Chunk) else [rec]


def _chunk_records(chunk: Chunk, kind: str, resync: bool) -> list[McapRecord]:
    """The records of the chunk, decompressed and checked against its CRC; else :class:`_Bad`."""
    if chunk.compression not in ("", "zstd", "lz4"):
        raise _Bad(kind, f"expected a compression of '', 'zstd' or 'lz4', got {chunk.compression!r}", False)
    if chunk.uncompressed_size > MAX_UNCOMPRESSED:
        raise _Bad(kind, f"expected an uncompressed size of at most {MAX_UNCOMPRESSED} bytes, got {chunk.uncompressed_size}", False)
    if resync and chunk.uncompressed_crc == 0:
        raise _Bad(kind, "expected a CRC to check it by, got 0", False)
    try:
        return breakup_chunk(chunk, validate_crc=True)
    except CRCValidationError as exc:
        raise _Bad(kind, f"expected its data to match its CRC {exc.expected:#010x}, computed {exc.actual:#010x}", False) from None
    except Exception as exc:  # noqa: BLE001 - a decompressor's or a parser's error: the chunk is damaged
        raise _Bad(kind, f"expected {chunk.compression or 'uncompressed'} data of {chunk.uncompressed_size} bytes, got {type(exc).__name__}: {exc}", False) from None


def _resync(mm: mmap.mmap, start: int) -> int | None:
    """The offset of the next plausible record at or after ``start`` (see the module's docstring), or None."""
    marks = [bytes([op]) for op in RESYNC]
    nxt = {m: mm.find(m, start) for m in marks}
    while True:
        live = [q for q in nxt.values() if q >= 0]
        if not live:
            return None
        q = min(live)
        try:
            _record_at(mm, q, resync=True)
            return q
        except _Bad:
            for m, at in nxt.items():
                if at == q:
                    nxt[m] = mm.find(m, q + 1)
