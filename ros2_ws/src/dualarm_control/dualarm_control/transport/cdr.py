"""The loop's messages to and from CDR bytes in Python: a codec per message type.

A :class:`Codec` is generated per message type from its ``SLOT_TYPES`` (the rosidl type of
each field) as Python source: runs of fixed-size fields are one ``struct`` each (one per
alignment phase, since CDR aligns 8-byte fields to the stream), strings and sequences are
read in place, and a decoded message is built by filling its slots. The encoding is plain
little-endian CDR (XCDR1, what Fast DDS writes for ROS 2 types; padding bytes zero); a
decoder given other bytes (a big-endian or XCDR2 writer, a truncated buffer) hands them to
rclpy's deserialize_message, which reads or rejects them as a typed subscription would. A
type with a field the generator does not cover (wide strings, bytes, chars, sequences or
arrays of messages or of strings in arrays) gets no codec and stays on rclpy; so does every
type whose codec fails its check (a sample with every field set, both ways, against rclpy's
own serialization) when it is made. :mod:`cdr_endpoints` puts a node's DDS endpoints on
these codecs; what they buy: docs/performance.md.
"""

from __future__ import annotations

import array
from collections.abc import Callable
import struct
import sys

import numpy as np

from dualarm_control.exchange import stamp_nanoseconds

_CDR_LE = b'\x00\x01\x00\x00'     # encapsulation: plain CDR, little endian, no options
_NAMES_KEPT = 64      # string sequences an encoder remembers per field (names repeat)
_NAMES_RECENT = 4     # and a decoder: one type serves the topics of both arms in a node

# rosidl basic type: (struct code, size = alignment, array.array typecode, numpy dtype)
_BASIC = {
    'boolean': ('?', 1, None, None),
    'float': ('f', 4, 'f', np.float32), 'double': ('d', 8, 'd', np.float64),
    'int8': ('b', 1, 'b', np.int8), 'uint8': ('B', 1, 'B', np.uint8),
    'int16': ('h', 2, 'h', np.int16), 'uint16': ('H', 2, 'H', np.uint16),
    'int32': ('i', 4, 'i', np.int32), 'uint32': ('I', 4, 'I', np.uint32),
    'int64': ('q', 8, 'q', np.int64), 'uint64': ('Q', 8, 'Q', np.uint64),
}
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')     # builtin_interfaces/Time: sec, nanosec
_ZEROS = tuple(bytes(n) for n in range(8))


class UnsupportedTypeError(TypeError):
    """A message type the generator does not cover (the reason in the text)."""


class Codec:
    """Encode and decode one message type as CDR (see the module's docstring).

    ``encode(msg) -> bytes`` and ``decode(data) -> msg``; ``source`` is the generated code.
    """

    def __init__(self, msg_type: type) -> None:
        from rclpy.serialization import deserialize_message

        self.msg_type = msg_type
        generator = _Generator()
        self.source = generator.module(msg_type)
        namespace = dict(generator.constants, _U32=_U32, _ZEROS=_ZEROS, _CDR_LE=_CDR_LE,
                         _CDR_LE_ID=_CDR_LE[:2], _array=array.array, _np=np,
                         _new=object.__new__, _deserialize=deserialize_message,
                         _strings=_strings, _string_block=_string_block)
        exec(compile(self.source, f'<cdr codec of {msg_type.__name__}>', 'exec'), namespace)
        self.encode: Callable[[object], bytes] = namespace['encode']
        self.decode: Callable[[bytes], object] = namespace['decode']


def _supported_platform() -> bool:
    return sys.byteorder == 'little' and all(
        array.array(typecode).itemsize == size
        for _, size, typecode, _ in _BASIC.values() if typecode is not None)


_CODECS: dict[type, Codec | None] = {}


def codec_for(msg_type: type) -> Codec | None:
    """Return the checked codec of ``msg_type``, or None when rclpy must do it (cached)."""
    if msg_type not in _CODECS:
        codec = None
        if _supported_platform():
            try:
                codec = Codec(msg_type)
            except Exception:     # noqa: BLE001 - not covered (or a generated class of
                codec = None      # another rosidl, without the slots it fills): rclpy's
            if codec is not None and not _agrees_with_rclpy(codec):
                codec = None
        _CODECS[msg_type] = codec
    return _CODECS[msg_type]


def sample_message(msg_type: type, seed: int = 1):
    """Return a ``msg_type`` with every field set to a value of its own (not the default).

    Strings of different lengths, sequences of 1-3 elements, numbers from ``seed``: what a
    codec's check needs to see every field land in its place.
    """
    from rosidl_parser.definition import (
        AbstractNestedType,
        AbstractSequence,
        AbstractString,
        Array,
        BasicType,
        NamespacedType,
    )

    msg = msg_type()
    for index, (name, slot_type) in enumerate(zip(msg_type.get_fields_and_field_types(),
                                                  msg_type.SLOT_TYPES, strict=True)):
        value_seed = seed * 31 + index
        if isinstance(slot_type, NamespacedType):
            setattr(msg, name, sample_message(type(getattr(msg, name)), value_seed))
            continue
        element = slot_type.value_type if isinstance(slot_type, AbstractNestedType) \
            else slot_type
        if isinstance(slot_type, Array):
            count = slot_type.size
        elif isinstance(slot_type, AbstractSequence):
            count = 1 + value_seed % 3
        else:
            count = None
        values = [_sample_value(element, value_seed + k) for k in range(count or 1)]
        if isinstance(element, (BasicType, AbstractString)):
            setattr(msg, name, values if count is not None else values[0])
    return msg


def _sample_value(element, seed: int):
    from rosidl_parser.definition import AbstractString

    if isinstance(element, AbstractString):
        return 'x' * (seed % 5) + f'é{seed}'
    typename = element.typename
    if typename == 'boolean':
        return seed % 2 == 1
    if typename in ('float', 'double'):
        return float(seed % 97) * 0.5 + 0.25
    if typename in _BASIC:
        return seed % 100
    return None


def _agrees_with_rclpy(codec: Codec) -> bool:
    """Check a codec both ways against rclpy on samples that set every field."""
    from rclpy.serialization import deserialize_message, serialize_message

    for seed in (1, 2, 3):
        try:
            msg = sample_message(codec.msg_type, seed)
            if codec.decode(serialize_message(msg)) != msg or \
                    deserialize_message(codec.encode(msg), codec.msg_type) != msg:
                return False
        except Exception:        # noqa: BLE001 - any failure: the type stays on rclpy
            return False
    return True


def _strings(data: bytes, o: int, recent: list) -> tuple[list, int]:
    """Read a sequence of strings at ``o`` (4-aligned); return it and the offset after.

    ``recent`` holds (bytes, strings) of the field's last few sequences, newest first: the
    loop's joint names repeat (one arm's or the other's), and comparing their bytes is
    cheaper than decoding them.
    """
    for block, strings in recent:
        if data.startswith(block, o):
            return list(strings), o + len(block)
    start = o
    count, = _U32.unpack_from(data, o)
    o += 4
    strings = []
    for _ in range(count):
        o += -o & 3
        n, = _U32.unpack_from(data, o)
        strings.append(data[o + 4:o + 3 + n].decode())
        o += 4 + n
    recent.insert(0, (data[start:o], tuple(strings)))
    del recent[_NAMES_RECENT:]
    return strings, o


def _string_block(strings, kept: dict) -> bytes:
    """Return a sequence of strings as CDR from a 4-aligned offset (remembered in ``kept``)."""
    key = tuple(strings)
    block = kept.get(key)
    if block is None:
        out = bytearray(_U32.pack(len(key)))
        for string in key:
            encoded = string.encode()
            out += _ZEROS[-len(out) & 3]
            out += _U32.pack(len(encoded) + 1) + encoded + b'\x00'
        block = bytes(out)
        if len(kept) < _NAMES_KEPT:
            kept[key] = block
    return block


class _Generator:
    """Writes the Python source of a type's encode and decode (see :class:`Codec`)."""

    def __init__(self) -> None:
        self.constants: dict[str, object] = {}
        self._names = 0
        self.decode_lines: list[str] = []
        self.encode_lines: list[str] = []
        self._run: list[tuple[str, str]] = []     # (encode expression, decode variable)
        self._run_codes: list[str] = []

    def _name(self, prefix: str) -> str:
        self._names += 1
        return f'{prefix}{self._names}'

    def _constant(self, prefix: str, value) -> str:
        name = self._name(prefix)
        self.constants[name] = value
        return name

    def module(self, msg_type: type) -> str:
        decode_root = self._message(msg_type, 'm')
        self._flush_run()
        root = self._constant('T', msg_type)
        lines = ['def decode(data):',
                 '    if data[:2] != _CDR_LE_ID:',
                 f'        return _deserialize(data, {root})',
                 '    try:',
                 '        o = 4']
        lines += ['        ' + line for line in self.decode_lines]
        lines += ['    except Exception:',
                  f'        return _deserialize(data, {root})',
                  f'    return {decode_root}',
                  '',
                  'def encode(m):',
                  '    parts = [_CDR_LE]',
                  '    o = 4']
        lines += ['    ' + line for line in self.encode_lines]
        lines += ["    return b''.join(parts)", '']
        return '\n'.join(lines)

    def _message(self, msg_type: type, expression: str) -> str:
        """Emit a message's fields; return the decode variable that holds the message."""
        from rosidl_parser.definition import (
            AbstractSequence,
            AbstractString,
            Array,
            BasicType,
            NamespacedType,
        )

        built = self._name('v')
        prototype = msg_type()      # its nested messages' classes, its _check_fields
        fields = []
        for name, slot_type in zip(msg_type.get_fields_and_field_types(),
                                   msg_type.SLOT_TYPES, strict=True):
            slot = '_' + name
            source = f'{expression}.{slot}'
            if isinstance(slot_type, NamespacedType):
                nested = type(getattr(prototype, name))
                local = self._name('e')
                self._flush_run()
                self.encode_lines.append(f'{local} = {source}')
                fields.append((slot, self._message(nested, local)))
            elif isinstance(slot_type, BasicType):
                fields.append((slot, self._scalar(slot_type.typename, source)))
            elif isinstance(slot_type, AbstractString):
                if type(slot_type).__name__.endswith('WString'):
                    raise UnsupportedTypeError(f'{msg_type.__name__}.{name}: wide string')
                self._flush_run()
                fields.append((slot, self._string(source)))
            elif isinstance(slot_type, (Array, AbstractSequence)):
                self._flush_run()
                fields.append((slot, self._nested(msg_type, name, slot_type, source)))
            else:
                raise UnsupportedTypeError(f'{msg_type.__name__}.{name}: {slot_type!r}')
        self._flush_run()
        cls = self._constant('C', msg_type)
        check = self._constant('F', prototype._check_fields)
        self.decode_lines.append(f'{built} = _new({cls}); {built}._check_fields = {check}')
        for slot, variable in fields:
            self.decode_lines.append(f'{built}.{slot} = {variable}')
        return built

    def _scalar(self, typename: str, source: str) -> str:
        if typename not in _BASIC:
            raise UnsupportedTypeError(f'basic type {typename}')
        variable = self._name('s')
        self._run.append((source, variable))
        self._run_codes.append(typename)
        return variable

    def _flush_run(self) -> None:
        """Emit the pending run of fixed-size fields as one struct (per alignment phase)."""
        if not self._run:
            return
        sizes = [_BASIC[t][1] for t in self._run_codes]
        first = sizes[0]
        structs = {}
        for phase in range(0, 8, first):
            position, layout = phase, '<'
            for typename, size in zip(self._run_codes, sizes, strict=True):
                pad = -position & (size - 1)
                layout += 'x' * pad + _BASIC[typename][0]
                position += pad + size
            structs[phase] = struct.Struct(layout)
        table = self._constant('R', tuple(structs.get(p) for p in range(8)))
        sources = ', '.join(source for source, _ in self._run)
        variables = ', '.join(variable for _, variable in self._run) + ','
        if first > 1:
            self.decode_lines.append(f'o += (4 - o) & {first - 1}')
            self.encode_lines += [f'pad = (4 - o) & {first - 1}', 'if pad:',
                                  '    parts.append(_ZEROS[pad]); o += pad']
        self.decode_lines.append(f's = {table}[(o - 4) & 7]; {variables} = '
                                 f's.unpack_from(data, o); o += s.size')
        self.encode_lines.append(f's = {table}[(o - 4) & 7]; parts.append(s.pack({sources}));'
                                 f' o += s.size')
        self._run, self._run_codes = [], []

    def _string(self, source: str) -> str:
        variable = self._name('t')
        self.decode_lines += [
            'o += -o & 3',
            'n, = _U32.unpack_from(data, o)',
            f'{variable} = data[o + 4:o + 3 + n].decode(); o += 4 + n']
        encoded = self._name('b')
        self.encode_lines += [
            'pad = -o & 3',
            'if pad:',
            '    parts.append(_ZEROS[pad]); o += pad',
            f'{encoded} = {source}.encode()',
            f"parts.append(_U32.pack(len({encoded}) + 1)); parts.append({encoded});"
            f" parts.append(b'\\x00'); o += len({encoded}) + 5"]
        return variable

    def _nested(self, msg_type: type, name: str, slot_type, source: str) -> str:
        from rosidl_parser.definition import AbstractString, Array, BasicType

        element = slot_type.value_type
        variable = self._name('a')
        fixed = isinstance(slot_type, Array)
        if isinstance(element, AbstractString) and not fixed \
                and not type(element).__name__.endswith('WString'):
            kept = self._constant('K', [])
            encoded = self._constant('K', {})
            self.decode_lines += ['o += -o & 3',
                                  f'{variable}, o = _strings(data, o, {kept})']
            self.encode_lines += ['pad = -o & 3',
                                  'if pad:',
                                  '    parts.append(_ZEROS[pad]); o += pad',
                                  f'b = _string_block({source}, {encoded})',
                                  'parts.append(b); o += len(b)']
            return variable
        if not isinstance(element, BasicType) or element.typename not in _BASIC:
            raise UnsupportedTypeError(f'{msg_type.__name__}.{name}: {slot_type!r}')
        code, size, typecode, dtype = _BASIC[element.typename]
        if fixed:
            if typecode is None:
                raise UnsupportedTypeError(
                    f'{msg_type.__name__}.{name}: array of {element.typename}')
            count = slot_type.size
            dt = self._constant('D', np.dtype(dtype).newbyteorder('<'))
            self.decode_lines += [
                f'o += (4 - o) & {size - 1}' if size > 1 else 'pass',
                f'{variable} = _np.frombuffer(data, {dt}, {count}, o).astype({dt}.type);'
                f' o += {count * size}']
            self.encode_lines += [
                f'pad = (4 - o) & {size - 1}' if size > 1 else 'pad = 0',
                'if pad:',
                '    parts.append(_ZEROS[pad]); o += pad',
                f'b = _np.asarray({source}, {dt}).tobytes()',
                f'if len(b) != {count * size}:',
                f"    raise ValueError('{msg_type.__name__}.{name}: {count} values expected')",
                'parts.append(b); o += len(b)']
            return variable
        self.decode_lines += [
            'o += -o & 3',
            'n, = _U32.unpack_from(data, o); o += 4']
        if size == 8:
            self.decode_lines.append('if n: o += (4 - o) & 7')
        if typecode is None:        # booleans: a list of bool
            self.decode_lines.append(f'{variable} = [b != 0 for b in data[o:o + n]]; o += n')
            body = f'b = bytes(map(bool, {source}))'
        else:
            self.decode_lines.append(
                f"{variable} = _array('{typecode}', data[o:o + n * {size}]); o += n * {size}")
            body = (f"x = {source}\n"
                    f"b = (x if type(x) is _array and x.typecode == '{typecode}' "
                    f"else _array('{typecode}', x)).tobytes()")
        self.encode_lines += ['pad = -o & 3',
                              'if pad:',
                              '    parts.append(_ZEROS[pad]); o += pad']
        self.encode_lines += body.split('\n')
        self.encode_lines += [f'n = len(b) // {size}',
                              'parts.append(_U32.pack(n)); o += 4']
        if size == 8:
            self.encode_lines += ['if n and (o - 4) & 7:',
                                  '    parts.append(_ZEROS[4]); o += 4']
        self.encode_lines.append('parts.append(b); o += len(b)')
        return variable


def serialize(msg) -> bytes:
    """Return ``msg`` as CDR: by its codec when it has one, else by rclpy."""
    codec = codec_for(type(msg))
    if codec is None:
        from rclpy.serialization import serialize_message

        return serialize_message(msg)
    return codec.encode(msg)


def deserialize(data: bytes, msg_type: type):
    """Return the ``msg_type`` message in CDR ``data``: by its codec, else by rclpy."""
    codec = codec_for(msg_type)
    if codec is None:
        from rclpy.serialization import deserialize_message

        return deserialize_message(data, msg_type)
    return codec.decode(data)


def cdr_stamp(data: bytes) -> int:
    """Return a serialized stamped message's header stamp [ns].

    The stamp is its first field, after the 4-byte CDR encapsulation; little-endian, as
    every writer of the cell's graph sends.
    """
    return stamp_nanoseconds(*_STAMP.unpack_from(data, 4))
