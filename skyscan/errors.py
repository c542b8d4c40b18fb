"""The skyscan error hierarchy.

Library code raises these where a fault is found; only the CLI turns them into one line on stderr and
a non-zero exit. Every message names the file, field or value at fault.
"""

from __future__ import annotations


class SkyscanError(Exception):
    """Base class of every error skyscan raises on purpose."""


class ConfigError(SkyscanError):
    """A YAML config (or a dict standing for one) has an unknown, missing or mistyped key."""


class FormatError(SkyscanError):
    """A dataset or sequence file does not follow the skyscan MCAP format."""


class NotMcapError(FormatError):
    """A file that should be MCAP does not start with the MCAP magic."""


class TruncatedFileError(FormatError):
    """An MCAP file starts well but ends early: a crash or a copy cut it short."""


class FormatVersionError(FormatError):
    """A file or manifest has a ``format_version`` of another major version than this reader."""


class MissingTopicError(FormatError):
    """A sequence file lacks a topic the format requires."""


class SchemaError(FormatError):
    """A required topic carries another schema, schema encoding or message encoding than format v1."""


class CorruptFileError(FormatError):
    """A chunk's or the summary's CRC does not match its bytes: they changed after writing."""


class ManifestError(FormatError):
    """``dataset.yaml`` is missing, unreadable, or disagrees with the files beside it."""


class ChecksumError(FormatError):
    """A sequence file's sha256 differs from the one in the manifest."""


class RegistryError(SkyscanError):
    """A method name is unknown, or registered twice."""


class LayoutError(SkyscanError):
    """A scene layout cannot be placed (for instance too many objects for the field)."""


class DatasetExistsError(SkyscanError):
    """An output folder is not empty and neither overwrite nor resume was asked for."""


class OutputError(SkyscanError):
    """An output path cannot be written: a file where a folder should be, permissions, a read-only
    or full file system."""


class NotAvailableError(SkyscanError):
    """A CLI subcommand whose part of skyscan has not landed yet."""
