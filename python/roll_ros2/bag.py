"""Reading rosbag2 bags without ROS 2: a bag folder (metadata.yaml and its .mcap or .db3 files,
split bags included), a folder of .mcap files, or one .mcap file.

MCAP files are framed with the `mcap` library record by record, so a damaged or cut file gives
every message of its intact chunks, with a warning naming the bag, the byte where the damage
starts and, for a message its schema cannot decode, the topic. Messages are decoded with the
`rosbags` library (bench/bench_ros2.py weighs it against mcap-ros2-support) from the schemas
the bag itself carries (ros2msg or ros2idl), so a bag of any ROS 2 distribution is read in its
own message layout; a topic without a schema (old .db3 bags) is decoded with the definitions of
the bag's distribution where rosbags has them, and otherwise listed but not read.
"""

from __future__ import annotations

import logging
import re
import struct
import zlib
from io import BytesIO
from struct import error as struct_error
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Schema
from mcap.data_stream import ReadDataStream
from mcap.stream_reader import StreamReader, breakup_chunk
from roll_exec.mcap_log import NotAnMcapLog

MCAP_MAGIC = b"\x89MCAP0\r\n"
CONVERT = "convert it with `ros2 bag convert` (to the mcap storage) on a machine with ROS 2"

# A damaged bag is damage as a damaged roll log is: observe's reader_warnings collects it.
damage_log = logging.getLogger("roll_exec.mcap_log.ros2")
log = logging.getLogger("roll_ros2")


class BagError(NotAnMcapLog):
    """A path given as a bag cannot be read as one."""


@dataclass
class Topic:
    """A topic of a bag: its message type, how many messages it has (so far), and whether its
    messages can be decoded (`schema` False: no definition of its type is known)."""

    name: str
    type: str
    count: int = 0
    encoding: str = "cdr"
    schema: bool = True


class RawMessage(NamedTuple):
    topic: str
    log_time: int  # ns
    data: bytes
    offset: int  # byte of the file where its record (or chunk) starts; -1 where unknown
    file: Path


def is_bag(path: str | Path) -> bool:
    """Whether `path` is a ROS 2 bag rather than a log roll wrote: a folder (roll's logs are
    files), a .db3 file, or an MCAP file whose channels are ROS 2's (cdr-encoded)."""
    path = Path(path)
    if path.is_dir():  # a run folder of roll's, with its events.mcap, is no bag
        files = sorted(path.glob("*.mcap"), key=_natural)
        return (path / "metadata.yaml").is_file() or (bool(files) and is_bag(files[0]))
    if path.suffix == ".db3":
        return True
    if not path.is_file():
        return False
    try:
        with open(path, "rb") as file:
            if file.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                return False
            for record in _readable_records(StreamReader(file, skip_magic=True, emit_chunks=True).records):
                if isinstance(record, Header) and record.profile == "ros2":  # as rosbag2 writes it
                    return True
                if isinstance(record, Channel):
                    return not record.topic.startswith("/roll/") and record.message_encoding == "cdr"
    except OSError:
        return False
    return False


def _readable_records(records: Iterator[Any]) -> Iterator[Any]:
    """The records up to the first that cannot be read, those of intact chunks included."""
    try:
        for record in records:
            if isinstance(record, Chunk):
                try:
                    yield from breakup_chunk(record)
                except Exception:  # noqa: BLE001 - a damaged chunk: the next may say
                    continue
            else:
                yield record
    except (McapError, ValueError, EOFError, IndexError, KeyError, MemoryError, struct_error):
        return


def _natural(path: Path) -> list[Any]:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


class Decoder:
    """Decodes CDR messages with the definitions a bag carries, else its distribution's."""

    def __init__(self, distro: str | None = None) -> None:
        from rosbags.typesys import Stores, get_typestore

        self._store = get_typestore(Stores.EMPTY)
        store = Stores.__members__.get(f"ROS2_{distro.upper()}") if distro else None
        self._fallback = get_typestore(store or Stores.LATEST)
        self._decode = self._store.deserialize_cdr

    def register(self, msgtype: str, encoding: str, text: str) -> None:
        """Registers the bag's definition of `msgtype` (and the types it uses); raises ValueError."""
        from rosbags.typesys import get_types_from_idl, get_types_from_msg

        try:
            types = get_types_from_idl(text) if encoding == "ros2idl" else get_types_from_msg(text, msgtype)
            self._store.register(types)
        except Exception as error:  # rosbags' parse and registration errors share no base class
            raise ValueError(f"its definition of {msgtype} cannot be read ({error})") from None

    def knows(self, msgtype: str) -> bool:
        if msgtype in self._store.types:
            return True
        if msgtype not in self._fallback.types:
            return False
        self.register(msgtype, "ros2msg", self._fallback.generate_msgdef(msgtype)[0])
        return True

    def fields(self, msgtype: str) -> list[str]:
        cls = self._store.types.get(msgtype)
        return [name for name in getattr(cls, "__dataclass_fields__", {}) if name != "__msgtype__"]

    def decode(self, data: bytes, msgtype: str) -> Any:
        return self._decode(data, msgtype)


@dataclass
class Bag:
    """A bag's files, its topics and its messages, read as a stream (`messages`)."""

    path: Path
    files: list[Path]
    storage: str  # mcap or sqlite3
    distro: str | None = None
    topics: dict[str, Topic] = field(default_factory=dict)
    damaged: bool = False

    def __post_init__(self) -> None:
        self.decoder = Decoder(self.distro)
        self._channels: dict[tuple[Path, int], Topic] = {}
        self._schemas: dict[tuple[Path, int], Schema] = {}

    @property
    def name(self) -> str:
        return self.path.stem if self.path.is_file() else self.path.resolve().name

    def messages(self, wanted: set[str] | None = None) -> Iterator[RawMessage]:
        """Every message in log order (of topics in `wanted`, if given), file after file."""
        for file in self.files:
            if self.storage == "sqlite3":
                yield from self._sqlite_messages(wanted)
                return
            yield from self._mcap_messages(file, wanted)

    # -- MCAP ------------------------------------------------------------------------------

    def _mcap_messages(self, file: Path, wanted: set[str] | None) -> Iterator[RawMessage]:
        with open(file, "rb") as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                self._damage(file, 0, "it does not start with the MCAP magic bytes: it is no MCAP file")
                return
            records = StreamReader(stream, skip_magic=True, emit_chunks=True).records
            while True:
                offset = stream.tell()
                try:
                    record = next(records)
                except StopIteration:
                    return
                except (McapError, ValueError, EOFError, OSError, IndexError, KeyError, MemoryError, struct_error) as error:
                    self._damage(file, offset, f"a record cannot be read there ({_why(error)})")
                    return
                if isinstance(record, Chunk):
                    yield from self._chunk_messages(file, offset, record, wanted)
                elif isinstance(record, Message):
                    yield from self._take_messages(file, offset, [record], wanted)
                elif isinstance(record, (Schema, Channel)):
                    self._take(file, offset, record)
                elif isinstance(record, (DataEnd, Footer)):
                    return  # the summary after it repeats what was read

    def _chunk_messages(self, file: Path, offset: int, chunk: Chunk, wanted: set[str] | None) -> Iterator[RawMessage]:
        try:
            data = _chunk_data(chunk)
        except Exception as error:  # a bad compression or CRC: the chunk is lost, the file goes on
            self._damage(file, offset, f"its chunk cannot be read ({_why(error)}); the chunks after it are read")
            return
        messages: list[tuple[int, int, int, int]] = []  # log time, channel, start, end of the data
        position, size = 0, len(data)
        view = memoryview(data)
        while position < size:
            if position + 9 > size:
                self._damage(file, offset, "its chunk ends inside a record; the chunks after it are read")
                break
            opcode, length = _RECORD.unpack_from(data, position)
            start, end = position + 9, position + 9 + length
            if end > size:
                self._damage(file, offset, "a record of its chunk runs past the chunk's end; the chunks after it "
                                           "are read")
                break
            if opcode == _MESSAGE:
                channel, _, log_time, _ = _MESSAGE_HEAD.unpack_from(data, start)
                messages.append((log_time, channel, start + _MESSAGE_HEAD.size, end))
            elif opcode in (_SCHEMA, _CHANNEL):
                stream = ReadDataStream(BytesIO(view[start:end]))
                self._take(file, offset, Schema.read(stream) if opcode == _SCHEMA else Channel.read(stream))
            position = end
        messages.sort(key=lambda message: message[0])  # a chunk's messages need not be in order
        channels = self._channels
        for log_time, channel, start, end in messages:
            topic = channels.get((file, channel))
            if topic is None:
                continue  # its channel was in a damaged part: already warned about
            topic.count += 1
            if wanted is None or topic.name in wanted:
                yield RawMessage(topic.name, log_time, view[start:end], offset, file)

    def _take(self, file: Path, offset: int, record: Any) -> None:
        if isinstance(record, Schema):
            self._schemas[(file, record.id)] = record
        elif isinstance(record, Channel):
            schema = self._schemas.get((file, record.schema_id))
            topic = self.topics.get(record.topic) or Topic(record.topic, schema.name if schema else "",
                                                           encoding=record.message_encoding)
            self.topics.setdefault(record.topic, topic)
            self._channels[(file, record.id)] = topic
            self._register(topic, schema, file, offset)

    def _register(self, topic: Topic, schema: Schema | None, file: Path, offset: int) -> None:
        if topic.encoding != "cdr":
            topic.schema = False
            return
        if schema is not None and schema.data:
            try:
                self.decoder.register(schema.name, schema.encoding, schema.data.decode("utf-8", "replace"))
                return
            except ValueError as error:
                log.warning("%s: topic %s (byte %d of %s): %s", self.path, topic.name, offset, file.name, error)
        topic.schema = bool(topic.type) and self.decoder.knows(topic.type)

    def _take_messages(self, file: Path, offset: int, messages: list[Message],
                       wanted: set[str] | None) -> Iterator[RawMessage]:
        channels = self._channels
        for message in messages:
            topic = channels.get((file, message.channel_id))
            if topic is None:
                continue  # its channel was in a damaged part: already warned about
            topic.count += 1
            if wanted is None or topic.name in wanted:
                yield RawMessage(topic.name, message.log_time, message.data, offset, file)

    def _damage(self, file: Path, offset: int, what: str) -> None:
        self.damaged = True
        where = f"{self.path}" if file == self.path else f"{self.path} ({file.name})"
        damage_log.warning("%s is damaged from byte %d: %s; the messages before it are used", where, offset, what)

    # -- SQLite (.db3) ---------------------------------------------------------------------

    def _sqlite_messages(self, wanted: set[str] | None) -> Iterator[RawMessage]:
        from rosbags.rosbag2 import Reader

        try:
            reader = Reader(self.path)
            reader.open()
        except Exception as error:  # rosbags' ReaderError and the sqlite errors under it
            raise BagError(f"{self.path}: its .db3 storage cannot be read ({_why(error)}); {CONVERT}") from None
        try:
            for connection in reader.connections:
                topic = self.topics.setdefault(connection.topic, Topic(connection.topic, connection.msgtype,
                                                                       connection.msgcount))
                definition = connection.msgdef
                text = getattr(definition, "data", "") or ""
                if text:
                    fmt = getattr(getattr(definition, "format", None), "name", "MSG")
                    try:
                        self.decoder.register(connection.msgtype, "ros2idl" if fmt == "IDL" else "ros2msg", text)
                        continue
                    except ValueError:
                        pass
                topic.schema = self.decoder.knows(connection.msgtype)
            chosen = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for connection, log_time, data in reader.messages(connections=chosen):
                yield RawMessage(connection.topic, log_time, data, -1, self.path)
        except Exception as error:
            self._damage(self.path, -1, f"its database cannot be read on ({_why(error)})")
        finally:
            reader.close()


_RECORD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_SCHEMA, _CHANNEL, _MESSAGE = 0x03, 0x04, 0x05


def _chunk_data(chunk: Chunk) -> bytes:
    """A chunk's records, decompressed and checked against its CRC."""
    if chunk.compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"its compression {chunk.compression!r} is not supported")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("its CRC does not match its records")
    return data


def _why(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}" if str(error) else type(error).__name__


def open_bag(path: str | Path) -> Bag:
    """The bag at `path`; raises BagError saying what is wrong and what to give instead."""
    path = Path(path)
    if path.is_dir():
        return _bag_folder(path)
    if path.suffix == ".db3":
        raise BagError(f"{path} is a .db3 file of a bag: give the bag's folder (with its metadata.yaml), "
                       f"or {CONVERT}")
    if not path.is_file():
        raise BagError(f"no such bag: {path}")
    return Bag(path, [path], "mcap")


def _bag_folder(path: Path) -> Bag:
    metadata = path / "metadata.yaml"
    if not metadata.is_file():
        files = sorted(path.glob("*.mcap"), key=_natural)
        if not files:
            raise BagError(f"{path} is no bag: it has no metadata.yaml and no .mcap files"
                           + (f" (its .db3 files need their metadata.yaml, or {CONVERT})" if any(path.glob("*.db3"))
                              else ""))
        return Bag(path, files, "mcap")
    info = _metadata(metadata)
    storage = str(info.get("storage_identifier", "mcap"))
    names = [str(name) for name in info.get("relative_file_paths", [])]
    files = [path / name for name in names] or sorted(path.glob("*.mcap") if storage == "mcap" else path.glob("*.db3"),
                                                       key=_natural)
    outside = [str(file) for file in files if not file.resolve().is_relative_to(path.resolve())]
    if outside:
        raise BagError(f"{metadata} names files outside the bag's folder: {', '.join(outside)}; a bag's "
                       "relative_file_paths are names of files in its folder")
    missing = [str(file) for file in files if not file.is_file()]
    if missing:
        raise BagError(f"{metadata} names files that are not there: {', '.join(missing)}")
    if storage not in ("mcap", "sqlite3"):
        raise BagError(f"{path}: its storage {storage!r} is neither mcap nor sqlite3; {CONVERT}")
    distro = info.get("ros_distro")
    return Bag(path, files, storage, str(distro) if distro else None)


def _metadata(metadata: Path) -> dict[str, Any]:
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    try:
        document = YAML(typ="safe").load(metadata.read_text(encoding="utf-8"))
    except (YAMLError, UnicodeDecodeError) as error:
        raise BagError(f"{metadata} cannot be read as YAML ({_why(error)}): write it as rosbag2 does, "
                       "or remove it to read the folder's .mcap files in the order of their names") from None
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{metadata} has no rosbag2_bagfile_information: it is no rosbag2 metadata file")
    return info
