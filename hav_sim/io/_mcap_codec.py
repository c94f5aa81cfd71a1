"""The protobuf codec of a sensor log: block and preview messages, straight from numpy.

The protobuf runtime would cost a Python object per message and a copy per field;
writing the wire format by hand (a few varints and the packed bytes of each column)
keeps a block one ``tobytes`` per channel, byte-identical to the runtime's
serialization, and decoding gives numpy views of the packed fields.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Iterable

import numpy as np
from google.protobuf import descriptor_pb2

from hav_sim.io._mcap_layout import HEADER_FIELDS, PACKAGE, FieldType
from hav_sim.io.channels import Channel

WIRE_VARINT, WIRE_FIXED64, WIRE_LEN, WIRE_FIXED32 = 0, 1, 2, 5
WIRE_DTYPES = {FieldType.TYPE_FLOAT: np.dtype("<f4"), FieldType.TYPE_DOUBLE: np.dtype("<f8")}

# ---------------------------------------------------------------- protobuf wire format


def _varint(value: int) -> bytes:
    """Encode a non-negative integer as a protobuf base-128 varint."""
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def tag(number: int, wire_type: int) -> bytes:
    """Encode a field key (field number and wire type).

    Parameters
    ----------
    number : int
        Field number (>= 1).
    wire_type : int
        One of the ``WIRE_*`` types.

    Returns
    -------
    bytes
        The key, a varint.

    Examples
    --------
    >>> tag(3, WIRE_LEN)
    b'\\x1a'
    """
    return _varint((number << 3) | wire_type)


def _double_field(number: int, value: float) -> bytes:
    """Encode a proto3 ``double`` field.

    Proto3 fields without presence are omitted when all their bits are zero (so -0.0
    is written); doing the same keeps the message byte-identical to the runtime's.
    """
    raw = struct.pack("<d", value)
    return b"" if raw == bytes(8) else tag(number, WIRE_FIXED64) + raw


def _packed_header(number: int, n_bytes: int) -> bytes:
    """Key and length of a packed repeated field of ``n_bytes`` bytes."""
    return tag(number, WIRE_LEN) + _varint(n_bytes)


def encode_block(t0_s: float, dt_s: float, columns: np.ndarray) -> bytes:
    """Serialize one block message straight from numpy.

    Parameters
    ----------
    t0_s, dt_s : float
        Time of the first sample and sample interval, s.
    columns : ndarray, shape (nch, n)
        Samples per channel, C-contiguous in the wire dtype (``<f4`` or ``<f8``).

    Returns
    -------
    bytes
        The message, byte-identical to the protobuf runtime's serialization.

    Examples
    --------
    >>> encode_block(0.0, 0.5, np.array([[1.0]], dtype="<f4")).hex()
    '11000000000000e03f1a040000803f'
    """
    parts = [_double_field(1, t0_s), _double_field(2, dt_s)]
    n_bytes = columns.shape[1] * columns.itemsize
    if n_bytes:  # the runtime omits empty repeated fields
        for k, column in enumerate(columns):
            parts.append(_packed_header(3 + k, n_bytes))
            parts.append(column.tobytes())
    return b"".join(parts)


def wire_fields(data: bytes) -> dict[int, list[tuple[int, int, int]]]:
    """Split a protobuf message into fields.

    Parameters
    ----------
    data : bytes
        A serialized message.

    Returns
    -------
    dict
        field number -> list of (wire type, start, end) byte ranges of the payloads.

    Raises
    ------
    ValueError
        On an unknown wire type or a field that runs past the end of the message.
    IndexError
        On a message cut inside a varint.
    """
    fields: dict[int, list[tuple[int, int, int]]] = {}
    pos, size = 0, len(data)
    while pos < size:
        key, pos = _read_varint(data, pos)
        number, wire = key >> 3, key & 7
        if wire == WIRE_VARINT:
            start = pos
            _, pos = _read_varint(data, pos)
        elif wire == WIRE_FIXED64:
            start, pos = pos, pos + 8
        elif wire == WIRE_LEN:
            length, start = _read_varint(data, pos)
            pos = start + length
        elif wire == WIRE_FIXED32:
            start, pos = pos, pos + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        if pos > size:
            raise ValueError("protobuf field runs past the end of the message")
        fields.setdefault(number, []).append((wire, start, pos))
    return fields


def _read_varint(data: bytes, pos: int) -> tuple[int, int]:
    """Decode the varint at ``pos``; return it and the position after it."""
    value, shift = 0, 0
    while True:
        byte = data[pos]  # IndexError on a cut message, caught as corruption
        pos += 1
        value |= (byte & 0x7F) << shift
        if byte < 0x80:
            return value, pos
        shift += 7


def decode_block(
    data: bytes, fields: dict[int, tuple[str, np.dtype]], topic: str, shuffled: frozenset[int] = frozenset()
) -> tuple[float, float, list[np.ndarray]]:
    """Decode one block message: its ``t0_s``, ``dt_s`` and a numpy view per channel field.

    Parameters
    ----------
    data : bytes
        The message.
    fields : dict of int to (str, dtype)
        Its channel fields, from :func:`block_fields`.
    topic : str
        Its topic, for the error.
    shuffled : frozenset of int
        The fields that are byte-shuffled ``bytes`` (layout 2, :func:`encode_shuffled_block`).

    Returns
    -------
    t0_s, dt_s : float
        Time of the first sample and sample interval, s (0.0 when absent).
    arrays : list of ndarray
        The samples of each field, in the order of ``fields`` (packed fields as read-only
        views of ``data``).

    Raises
    ------
    ValueError
        If the message is malformed or its channels have unequal lengths.
    """
    wire = wire_fields(data)
    t0, dt = (struct.unpack_from("<d", data, wire[k][-1][1])[0] if k in wire else 0.0 for k in (1, 2))
    arrays = []
    for number, (_, dtype) in fields.items():
        spans = [data[start:end] for w, start, end in wire.get(number, ()) if w == WIRE_LEN]
        if number in shuffled:  # a bytes field: its last occurrence counts
            arrays.append(unshuffle(spans[-1] if spans else b"", dtype))
            continue
        # A packed field may legally come in several pieces; ours come in one.
        arrays.append(np.frombuffer(b"".join(spans) if len(spans) != 1 else spans[0], dtype=dtype))
    if len({a.size for a in arrays}) > 1:
        raise ValueError(f"a message on {topic} has channels of unequal length")
    return t0, dt, arrays


# ---------------------------------------------------------------- descriptors


def block_descriptor(name: str, channels: Iterable[Channel], field_type: int) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a block message (proto3: repeated scalars are packed).

    Parameters
    ----------
    name : str
        The message name (:func:`~hav_sim.io._mcap_layout.message_name`).
    channels : iterable of Channel
        Its channels, fields 3, 4, ...
    field_type : int
        Their protobuf type (``TYPE_FLOAT`` or ``TYPE_DOUBLE``).

    Returns
    -------
    DescriptorProto
        ``double t0_s = 1; double dt_s = 2;`` and one packed repeated field per channel.
    """
    msg = descriptor_pb2.DescriptorProto(name=name)
    for number, header in enumerate(HEADER_FIELDS, start=1):
        msg.field.add(name=header, number=number, type=FieldType.TYPE_DOUBLE, label=FieldType.LABEL_OPTIONAL)
    for number, channel in enumerate(channels, start=3):
        msg.field.add(name=channel.name, number=number, type=field_type, label=FieldType.LABEL_REPEATED)
    return msg


def block_fields(
    schema_name: str, schema_data: bytes, topic: str, dtypes: dict[str, str] | None = None
) -> dict[int, tuple[str, np.dtype]]:
    """Channel fields of the block message a schema names (layout 1 or 2).

    Parameters
    ----------
    schema_name : str
        The schema's name, ``<package>.<message>``.
    schema_data : bytes
        The schema, a binary FileDescriptorSet.
    topic : str
        The topic, for the error.
    dtypes : dict of str to str, optional
        Layout 2: the stored dtype of each ``bytes`` channel field (channel metadata ``dtypes``).

    Returns
    -------
    dict of int to (str, dtype)
        Field number -> (channel name, dtype) of each packed float field (layout 1) or
        byte-shuffled ``bytes`` field named in ``dtypes`` (layout 2).

    Raises
    ------
    ValueError
        If the schema holds no message of its name, or ``dtypes`` names a dtype that is
        not ``<f4`` or ``<f8``.
    """
    shuffled = {}
    for name, text in (dtypes or {}).items():
        if text not in ("<f4", "<f8"):
            raise ValueError(f"{topic}: channel {name} has dtype {text!r} (allowed: <f4, <f8)")
        shuffled[name] = np.dtype(text)
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    package, _, name = schema_name.rpartition(".")
    for fd in fds.file:
        for msg in fd.message_type:
            if fd.package == package and msg.name == name:
                packed = {
                    f.number: (f.name, WIRE_DTYPES[f.type])
                    for f in msg.field
                    if f.label == FieldType.LABEL_REPEATED and f.type in WIRE_DTYPES
                }
                packed.update(
                    {
                        f.number: (f.name, shuffled[f.name])
                        for f in msg.field
                        if f.type == FieldType.TYPE_BYTES and f.name in shuffled
                    }
                )
                return dict(sorted(packed.items()))
    raise ValueError(f"schema {schema_name} of {topic} has no message {name}")


def preview_descriptor(names: Iterable[str]) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a preview message, one ``double`` per channel from 1.

    The file is proto2: its ``optional`` fields have presence and are written even when
    0.0, so every preview message has the same size and the same layout (see
    :func:`preview_dtype`), and still equals the runtime's serialization.

    Parameters
    ----------
    names : iterable of str
        The preview channels, fields 1, 2, ...

    Returns
    -------
    DescriptorProto
        Message ``Preview``, one optional ``double`` per channel.
    """
    msg = descriptor_pb2.DescriptorProto(name="Preview")
    for number, name in enumerate(names, start=1):
        msg.field.add(name=name, number=number, type=FieldType.TYPE_DOUBLE, label=FieldType.LABEL_OPTIONAL)
    return msg


def file_descriptor_set(message: descriptor_pb2.DescriptorProto, syntax: str) -> bytes:
    """A binary FileDescriptorSet holding one file with one message (Foxglove's schema data).

    Parameters
    ----------
    message : DescriptorProto
        The message.
    syntax : {"proto2", "proto3"}
        The file's syntax.

    Returns
    -------
    bytes
        The serialized set; the file is ``hav_sim/<snake_name>.proto``.
    """
    fds = descriptor_pb2.FileDescriptorSet()
    fd = fds.file.add(name=f"{PACKAGE}/{_snake(message.name)}.proto", package=PACKAGE, syntax=syntax)
    fd.message_type.add().CopyFrom(message)
    return fds.SerializeToString()


def _snake(camel: str) -> str:
    """``AccelerationBlock`` -> ``acceleration_block``."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", camel).lower()


def preview_dtype(n_fields: int) -> np.dtype:
    """Structured dtype of one preview message: (key byte(s), ``<f8``) per field.

    Packed (no padding), so ``array.tobytes()`` is the concatenation of the messages.

    Parameters
    ----------
    n_fields : int
        Number of preview channels.

    Returns
    -------
    numpy.dtype
        Fields ``k1, v1, k2, v2, ...``.
    """
    return _keyed_dtype(n_fields, WIRE_FIXED64, "<f8")


def _keyed_dtype(n_fields: int, wire_type: int, value_format: str) -> np.dtype:
    """Packed fields ``k1, v1, k2, v2, ...``: each field's tag bytes, then its fixed-size value."""
    fields = []
    for number in range(1, n_fields + 1):
        fields += [(f"k{number}", f"S{len(tag(number, wire_type))}"), (f"v{number}", value_format)]
    return np.dtype(fields)


# ---------------------------------------------------------------- layout 2: byte-shuffled blocks


def round_mantissa(values: np.ndarray, bits: int) -> np.ndarray:
    """float64 values rounded to ``bits`` explicit mantissa bits (nearest, ties away from zero).

    The dropped low bits are zero, which the byte shuffle turns into runs of zero bytes
    that zstd stores in almost nothing; the relative error is at most ``2**-(bits + 1)``.
    Non-finite values are kept as they are.

    Parameters
    ----------
    values : ndarray
        float64 samples.
    bits : int
        Mantissa bits to keep, 1 to 52 (52: unchanged).

    Returns
    -------
    ndarray
        The rounded samples, float64.

    Examples
    --------
    >>> round_mantissa(np.array([1.0 + 2.0**-40, 3.0]), 36).tolist()
    [1.0, 3.0]
    """
    values = np.ascontiguousarray(values, dtype="<f8")
    if bits >= 52:
        return values
    drop = 52 - bits
    raw = values.view("<u8")
    rounded = ((raw + np.uint64(1 << (drop - 1))) & ~np.uint64((1 << drop) - 1)).view("<f8")
    return np.where(np.isfinite(values), rounded, values)


def encode_shuffled_block(t0_s: float, dt_s: float, columns: list[np.ndarray]) -> bytes:
    """Serialize one block message of layout 2: each channel a ``bytes`` field, byte-shuffled.

    A channel's n samples of k bytes go out as k runs of n bytes (all first bytes, then
    all second bytes, ...): the sign, exponent and leading mantissa bytes of neighbouring
    samples are alike, so the chunk compressor finds them, where interleaved they are not.

    Parameters
    ----------
    t0_s, dt_s : float
        Time of the first sample and sample interval, s.
    columns : list of ndarray
        One 1-D array per channel (``<f4`` or ``<f8``), all of one length.

    Returns
    -------
    bytes
        ``double t0_s = 1; double dt_s = 2;`` and ``bytes <channel> = 3, 4, ...``.

    Examples
    --------
    >>> encode_shuffled_block(0.0, 0.5, [np.array([1.0, 2.0], dtype="<f4")]).hex()
    '11000000000000e03f1a080000000080003f40'
    """
    parts = [_double_field(1, t0_s), _double_field(2, dt_s)]
    for k, column in enumerate(columns):
        if column.size:
            shuffled = np.ascontiguousarray(column).view(np.uint8).reshape(column.size, column.itemsize).T.tobytes()
            parts += [_packed_header(3 + k, len(shuffled)), shuffled]
    return b"".join(parts)


def unshuffle(data: bytes, dtype: np.dtype) -> np.ndarray:
    """The samples of one byte-shuffled field (see :func:`encode_shuffled_block`).

    Parameters
    ----------
    data : bytes
        The field's payload.
    dtype : numpy.dtype
        The stored dtype.

    Returns
    -------
    ndarray
        The samples.

    Raises
    ------
    ValueError
        If the payload is not a whole number of samples.
    """
    if len(data) % dtype.itemsize:
        raise ValueError(f"a shuffled field of {len(data)} bytes is not a whole number of {dtype} samples")
    planes = np.frombuffer(data, dtype=np.uint8).reshape(dtype.itemsize, -1)
    return np.ascontiguousarray(planes.T).view(dtype).ravel()


def shuffled_descriptor(name: str, channels: Iterable[Channel]) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a layout-2 block message: a ``bytes`` field per channel.

    Parameters
    ----------
    name : str
        The message name.
    channels : iterable of Channel
        Its channels, fields 3, 4, ...

    Returns
    -------
    DescriptorProto
        ``double t0_s = 1; double dt_s = 2;`` and ``bytes <channel>`` from 3.
    """
    msg = block_descriptor(name, (), FieldType.TYPE_DOUBLE)
    for number, channel in enumerate(channels, start=3):
        msg.field.add(name=channel.name, number=number, type=FieldType.TYPE_BYTES, label=FieldType.LABEL_OPTIONAL)
    return msg


def sample_descriptor(name: str, names: Iterable[str]) -> descriptor_pb2.DescriptorProto:
    """The ``DescriptorProto`` of a plot sample: one proto2 ``optional float`` per channel.

    Parameters
    ----------
    name : str
        The message name, e.g. ``AccelerationSample``.
    names : iterable of str
        The channels, fields 1, 2, ...

    Returns
    -------
    DescriptorProto
        The message.
    """
    msg = descriptor_pb2.DescriptorProto(name=name)
    for number, channel in enumerate(names, start=1):
        msg.field.add(name=channel, number=number, type=FieldType.TYPE_FLOAT, label=FieldType.LABEL_OPTIONAL)
    return msg


def sample_dtype(n_fields: int) -> np.dtype:
    """Structured dtype of one plot sample message: (key, ``<f4``) per field, packed.

    Parameters
    ----------
    n_fields : int
        Number of channels.

    Returns
    -------
    numpy.dtype
        Fields ``k1, v1, k2, v2, ...``.
    """
    return _keyed_dtype(n_fields, WIRE_FIXED32, "<f4")
