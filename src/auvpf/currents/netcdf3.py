"""The header of a classic NetCDF file: are all of its data in the file?

A NetCDF3 file (classic CDF-1, 64-bit offset CDF-2, 64-bit data CDF-5) is a header followed
by the variables' data at the offsets the header gives. The netCDF library reads data past
the end of a truncated file as zeros (or fill values) without a word, so a cut download would
run as a weaker current. :func:`check_netcdf3_complete` reads the header itself (the layout of
the NetCDF Classic Format Specification, Unidata) and refuses a file shorter than its header
says: cut in the header, or cut in the data of a fixed-size variable or of any record up to
the header's record count. HDF5-based files (NetCDF4) have checksums of their own and are not
looked at here.
"""

from __future__ import annotations

import math
import os
import struct

from ..inputs import InputError

#: Tags of the header's lists.
_DIMENSION, _VARIABLE, _ATTRIBUTE = 10, 11, 12
#: Bytes of one value of each nc_type (NC_BYTE .. NC_UINT64).
_TYPE_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 4, 6: 8, 7: 1, 8: 2, 9: 4, 10: 8, 11: 8}
#: Most dimensions, attributes or variables in one list of a header (the netCDF library's
#: own limits are far lower): a guard against a damaged header that would be read for long.
MAX_LIST = 2**20
#: numrecs of a file still being written by a streaming writer (record count unknown).
_STREAMING = (2**32 - 1, 2**64 - 1)


class _Truncated(Exception):
    """The header ends before its own description does."""


class _Invalid(Exception):
    """The header is not laid out as the specification says."""


class _Header:
    """Sequential big-endian reads from the start of a file, with a byte budget."""

    def __init__(self, fh, size: int, version: int):
        self.fh, self.size, self.pos = fh, size, 4
        self.wide = version == 5  # CDF-5: 64-bit counts and lengths
        self.offset64 = version != 1  # CDF-2 and CDF-5: 64-bit data offsets

    def bytes(self, n: int) -> bytes:
        if n < 0 or self.pos + n > self.size:
            raise _Truncated
        data = self.fh.read(n)
        if len(data) != n:
            raise _Truncated
        self.pos += n
        return data

    def uint32(self) -> int:
        return struct.unpack(">I", self.bytes(4))[0]

    def uint64(self) -> int:
        return struct.unpack(">Q", self.bytes(8))[0]

    def count(self) -> int:
        """A NON_NEG: 4 bytes (CDF-1, CDF-2) or 8 bytes (CDF-5)."""
        return self.uint64() if self.wide else self.uint32()

    def padded(self, n: int) -> bytes:
        data = self.bytes(n)
        self.bytes((-n) % 4)
        return data

    def name(self) -> str:
        n = self.count()
        if n == 0:
            raise _Invalid(f"an empty name at byte {self.pos}")
        return self.padded(n).decode("utf-8", errors="replace")

    def list_header(self, tag: int) -> int:
        """Elements of the list with this tag (0 for ABSENT)."""
        found, n = self.uint32(), self.count()
        if found == 0 and n == 0:
            return 0
        if found != tag:
            raise _Invalid(f"expected list tag {tag} at byte {self.pos - 8}, got {found}")
        if n > MAX_LIST:
            raise _Invalid(f"a list of {n} elements (more than {MAX_LIST})")
        return n

    def attributes(self) -> None:
        for _ in range(self.list_header(_ATTRIBUTE)):
            self.name()
            nc_type = self.uint32()
            if nc_type not in _TYPE_SIZES:
                raise _Invalid(f"unknown attribute type {nc_type}")
            self.padded(self.count() * _TYPE_SIZES[nc_type])


def netcdf3_version(path) -> int | None:
    """1, 2 or 5 for a classic NetCDF file (CDF-1, CDF-2, CDF-5), None for any other file."""
    with open(os.fspath(path), "rb") as fh:
        magic = fh.read(4)
    if len(magic) == 4 and magic[:3] == b"CDF" and magic[3] in (1, 2, 5):
        return magic[3]
    return None


def required_size(path) -> int:
    """Bytes a classic NetCDF file needs: the end of its header and of its last data.

    Each fixed-size variable needs ``begin + product(shape) * type size``; each record
    variable ``begin + (numrecs - 1) * recsize + product(shape[1:]) * type size``, with
    ``recsize`` the sum of the record variables' padded per-record sizes (unpadded for a
    single record variable). The trailing padding of the last data is not required.

    Raises
    ------
    ValueError
        Not a classic NetCDF file, a header cut short (the message starts ``truncated``) or
        not laid out as the specification says (``not a valid NetCDF file``).
    """
    name = os.fspath(path)
    size = os.path.getsize(name)
    version = netcdf3_version(name)
    if version is None:
        raise ValueError("not a classic NetCDF file")
    with open(name, "rb") as fh:
        fh.seek(4)
        h = _Header(fh, size, version)
        try:
            return _required(h)
        except _Truncated:
            raise ValueError(f"truncated: the file ends in its header, after {size} bytes "
                             f"(or it is not a valid NetCDF file)") from None
        except _Invalid as exc:
            raise ValueError(f"not a valid NetCDF file: {exc}") from None


def _required(h: _Header) -> int:
    numrecs = h.count()
    dims = []
    for _ in range(h.list_header(_DIMENSION)):
        h.name()
        dims.append(h.count())
    h.attributes()
    variables = []
    for _ in range(h.list_header(_VARIABLE)):
        h.name()
        ids = [h.count() for _ in range(h.count())]
        if any(i >= len(dims) for i in ids):
            raise _Invalid(f"a variable uses dimension {max(ids)} of {len(dims)}")
        h.attributes()
        nc_type = h.uint32()
        if nc_type not in _TYPE_SIZES:
            raise _Invalid(f"unknown variable type {nc_type}")
        h.count()  # vsize: overflows for large variables, recomputed from the shape
        begin = h.uint64() if h.offset64 else h.uint32()
        shape = [dims[i] for i in ids]
        record = bool(shape) and shape[0] == 0
        per_record = math.prod(shape[1:] if record else shape) * _TYPE_SIZES[nc_type]
        variables.append((begin, per_record, record))
    end = h.pos
    records = [v for v in variables if v[2]]
    if len(records) == 1:
        recsize = records[0][1]
    else:
        recsize = sum(n + (-n) % 4 for _, n, _ in records)
    count = 0 if numrecs in _STREAMING else numrecs
    for begin, per_record, record in variables:
        if record:
            if count > 0 and per_record > 0:
                end = max(end, begin + (count - 1) * recsize + per_record)
        elif per_record > 0:
            end = max(end, begin + per_record)
    return end


def check_netcdf3_complete(path, source: str) -> None:
    """Refuse a classic NetCDF file whose header or data the file does not hold in full.

    Any other file (NetCDF4/HDF5, or not NetCDF at all) passes; the reader judges it.

    Raises
    ------
    InputError
        The file ends in its header, has a header that is not valid, or is shorter than its
        header's data need (both sizes given).
    """
    try:
        if netcdf3_version(path) is None:
            return
        need = required_size(path)
    except OSError as exc:
        raise InputError(source, "", f"cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise InputError(source, "", str(exc)) from None
    have = os.path.getsize(os.fspath(path))
    if have < need:
        raise InputError(source, "", f"truncated: the header's variables need {need} bytes "
                                     f"but the file has {have}")
